"""The ``latte`` command's library half (export, import, prelabel, poses, weights); ``app.cli`` adds the server.

Run as ``latte`` (``app.cli``, which adds ``serve`` and ``demo``); ``main`` here takes the
library's commands only, so that nothing in ``latte`` imports the web app.  One module per
concept: :mod:`~latte.cli.args` (the parser), :mod:`~latte.cli.labels` (export, import, history),
:mod:`~latte.cli.learn` (learn),
:mod:`~latte.cli.prelabel` (prelabel, weights) and :mod:`~latte.cli.sequences` (poses, track).
"""

from __future__ import annotations

import argparse
import sys

from latte.cli.args import add_model_args, build_parser, config_arg, int_arg, path_arg
from latte.cli.labels import cmd_export, cmd_history, cmd_import, cmd_settings, make_demo_data
from latte.cli.learn import cmd_learn
from latte.cli.prelabel import cmd_prelabel, cmd_weights
from latte.cli.sequences import cmd_poses, cmd_track

__all__ = ["add_model_args", "build_parser", "config_arg", "int_arg", "main", "make_demo_data", "path_arg", "run"]


def main(argv: list[str] | None = None) -> int:
    """The library's commands (export, import, prelabel, weights); ``app.cli`` adds serve and demo."""
    return run(build_parser().parse_args(argv))


def run(args: argparse.Namespace) -> int:
    """Carry out a parsed library command; 2 with a message for bad input."""
    if args.command == "weights":
        return cmd_weights(args)
    from latte.dataset import DatasetError, UnknownIdError
    from latte.exchange import ExchangeError
    from latte.settings import SettingsError
    from latte.store import StoreError

    try:
        if args.command == "export":
            return cmd_export(args.data, args.annotations, args.format, args.out, args.sequence, args.verified_only,
                              args.with_scans)
        if args.command == "prelabel":
            return cmd_prelabel(args)
        if args.command == "poses":
            return cmd_poses(args)
        if args.command == "history":
            return cmd_history(args)
        if args.command == "track":
            return cmd_track(args)
        if args.command == "settings":
            return cmd_settings(args)
        if args.command == "learn":
            return cmd_learn(args)
        return cmd_import(args.data, args.annotations, args.format, args.sequence, args.labels, args.force)
    except (DatasetError, UnknownIdError, ExchangeError, SettingsError, StoreError, ValueError, OSError) as exc:
        print(f"latte {args.command}: {exc}", file=sys.stderr)
        return 2
