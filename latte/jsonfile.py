"""Reading a JSON file with the caller's error: what cannot be read, and what is not JSON, named."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def read_json(path: Path, error: type[Exception], what: str = "") -> Any:
    """The parsed contents of ``path``; raise ``error`` ("cannot read <what><path>: why" or "<path> is
    not JSON: why") when the file cannot be read or parsed."""
    try:
        return json.loads(Path(path).read_text())
    except OSError as exc:
        raise error(f"cannot read {what}{path}: {exc.strerror or exc}") from exc
    except ValueError as exc:  # a UnicodeDecodeError too
        raise error(f"{path} is not JSON: {exc}") from None
