"""Where model weights come from: a file the user names, else torchvision's cache or download.

The order, for every model (Mask R-CNN, the crop classifier):

1. a file named explicitly (a CLI flag or an app setting);
2. a file named by the model's environment variable (``LATTE_MASKRCNN_WEIGHTS``, ...);
3. torchvision's own cache (``$TORCH_HOME/hub/checkpoints/<file>``), as a user who ran
   torchvision online once has it;
4. torchvision's download into that cache, when downloads are allowed.

Where none works, :class:`WeightsUnavailable` says, in words, each way to provide them.

torch is imported only when a file is looked up or read, so that what merely names
these errors (the app's routes) starts without it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HASH_IN_NAME = re.compile(r"-([a-f0-9]+)\.")  # torchvision names files <name>-<sha256 prefix>.pth


class WeightsUnavailable(RuntimeError):
    """No weights file could be found or fetched; the message says how to provide one."""


class CheckpointError(ValueError):
    """A weights file that is not a state dict or checkpoint of the model it was given for."""


def read_weights_file(path: Path | str) -> dict[str, Any]:
    """The dict a PyTorch weights file holds (tensors only: ``weights_only``); raise CheckpointError."""
    import torch

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch.load raises struct, pickle, OS... errors on foreign bytes
        raise CheckpointError(f"{path} is not a readable PyTorch weights file: {exc}") from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{path} holds a {type(data).__name__}, not a state dict")
    return data


def state_dict_in(data: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint's model state (``{"model": ...}``, as LATTE and torchvision's references write
    them), or the dict itself (a plain state dict)."""
    return data["model"] if isinstance(data.get("model"), dict) else data


@dataclass(frozen=True)
class WeightsSource:
    """How one model's weights are looked for: its name in messages, its variable, its torchvision URL."""

    model: str  # "Mask R-CNN"
    env_var: str  # "LATTE_MASKRCNN_WEIGHTS"
    cli_flag: str  # "--maskrcnn-weights"
    url: str  # the torchvision weights URL (its file name is the cache's)

    @property
    def cache_path(self) -> Path:
        import torch

        return Path(torch.hub.get_dir()) / "checkpoints" / os.path.basename(self.url)

    def how_to(self) -> str:
        return (f"give a weights file with {self.cli_flag} FILE or the {self.env_var} environment variable, "
                f"or put torchvision's {self.cache_path.name} in {self.cache_path.parent} "
                "(torchvision downloads it there on first use when this machine is online)")


def resolve_weights(source: WeightsSource, explicit: str | Path | None = None, allow_download: bool = False,
                    env: dict[str, str] | None = None) -> Path:
    """Return the path of a readable weights file for ``source``; raise :class:`WeightsUnavailable`.

    A named file that does not exist is an error of its own (never silently replaced
    by the cache): the user asked for that file.
    """
    env = os.environ if env is None else env
    for named, how in ((explicit, "the weights file given"), (env.get(source.env_var), source.env_var)):
        if named:
            path = Path(named).expanduser()
            if not path.is_file():
                raise WeightsUnavailable(f"{source.model} weights: {how} ({path}) is not a file")
            return path
    if source.cache_path.is_file():
        return source.cache_path
    if allow_download:
        import torch

        source.cache_path.parent.mkdir(parents=True, exist_ok=True)
        prefix = HASH_IN_NAME.search(source.cache_path.name)
        try:  # torch writes a temporary file and renames it: an interrupted download leaves no file
            torch.hub.download_url_to_file(source.url, str(source.cache_path),
                                           hash_prefix=prefix.group(1) if prefix else None, progress=True)
        except (OSError, ValueError, RuntimeError) as exc:  # URLError is an OSError
            raise WeightsUnavailable(f"{source.model} weights could not be downloaded ({exc}); "
                                     + source.how_to()) from None
        return source.cache_path
    raise WeightsUnavailable(f"no {source.model} weights on this machine: " + source.how_to())


def describe(path: Path) -> str:
    """A short tag naming a weights file's identity (name, size, modification time) for caches."""
    stat = path.stat()
    return f"{path.stem}-{stat.st_size:x}-{int(stat.st_mtime):x}"
