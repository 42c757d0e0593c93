"""Where model weights come from: a file the user names, else torchvision's cache.

The order, for every model (Mask R-CNN, the crop classifier):

1. a file named explicitly (a CLI flag or an app setting);
2. a file named by the model's environment variable (``LATTE_MASKRCNN_WEIGHTS``, ...);
3. torchvision's own cache (``$TORCH_HOME/hub/checkpoints/<file>``), as a user who ran
   torchvision online once, or ``latte weights download``, has it.

Nothing here downloads on its own: :func:`download_weights` is called by the explicit
command (``latte weights download``) and by the retraining tool when asked.  Where no
file is found, :class:`WeightsUnavailable` says, in words, each way to provide one.

Finding a file imports nothing heavy (the cache folder is torch's documented rule, worked
out here): a server without weights answers "no weights" at once, not after torch loads.
torch is imported only to read or download a file.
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


def torch_hub_dir(env: dict[str, str] | None = None) -> Path:
    """torch's hub folder, by torch.hub.get_dir()'s documented rule, without importing torch.

    ``$TORCH_HOME/hub``, else ``$XDG_CACHE_HOME/torch/hub``, else ``~/.cache/torch/hub``.
    """
    env = os.environ if env is None else env
    home = env.get("TORCH_HOME") or os.path.join(env.get("XDG_CACHE_HOME") or "~/.cache", "torch")
    return Path(home).expanduser() / "hub"


@dataclass(frozen=True)
class WeightsSource:
    """How one model's weights are looked for: its name in messages, variable, flag and torchvision file."""

    model: str  # "Mask R-CNN"
    env_var: str  # "LATTE_MASKRCNN_WEIGHTS"
    cli_flag: str  # "--maskrcnn-weights"
    file_name: str  # torchvision's file name in its cache (the URL's last part; a test keeps them equal)
    torchvision_weights: str  # "module:Enum.MEMBER" of the torchvision weights, for their URL
    download_flag: str  # the flag of `latte weights download` that fetches them

    @property
    def cache_path(self) -> Path:
        return torch_hub_dir() / "checkpoints" / self.file_name

    @property
    def url(self) -> str:
        """torchvision's URL for these weights (imports torchvision)."""
        import importlib

        module, member = self.torchvision_weights.split(":")
        enum_name, value = member.split(".")
        return getattr(getattr(importlib.import_module(module), enum_name), value).url

    def how_to(self) -> str:
        return (f"give a weights file with {self.cli_flag} FILE or the {self.env_var} environment variable, or run "
                f"`latte weights download {self.download_flag}` (torchvision's {self.file_name}, "
                f"into {self.cache_path.parent})")


MASKRCNN_WEIGHTS = WeightsSource(
    "Mask R-CNN", "LATTE_MASKRCNN_WEIGHTS", "--maskrcnn-weights", "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth",
    "torchvision.models.detection:MaskRCNN_ResNet50_FPN_Weights.COCO_V1", "--maskrcnn")
CLASSIFIER_WEIGHTS = WeightsSource(
    "Inception v3 crop classifier", "LATTE_CLASSIFIER_WEIGHTS", "--classifier-weights",
    "inception_v3_google-0cc3c7bd.pth", "torchvision.models:Inception_V3_Weights.IMAGENET1K_V1", "--classifier")
RESNET50_WEIGHTS = WeightsSource(  # the retraining tool's ImageNet start
    "ResNet-50 ImageNet", "LATTE_RESNET50_WEIGHTS", "--imagenet-weights", "resnet50-0676ba61.pth",
    "torchvision.models:ResNet50_Weights.IMAGENET1K_V1", "--resnet50")
DOWNLOADABLE = {"maskrcnn": MASKRCNN_WEIGHTS, "classifier": CLASSIFIER_WEIGHTS, "resnet50": RESNET50_WEIGHTS}


def resolve_weights(source: WeightsSource, explicit: str | Path | None = None, allow_download: bool = False,
                    env: dict[str, str] | None = None) -> Path:
    """Return the path of a readable weights file for ``source``; raise :class:`WeightsUnavailable`.

    A named file that does not exist is an error of its own (never silently replaced
    by the cache): the user asked for that file.  ``allow_download`` (the retraining
    tool's explicit choice; never the server's) fetches a missing cache file.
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
        return download_weights(source)
    raise WeightsUnavailable(f"no {source.model} weights on this machine: " + source.how_to())


def download_weights(source: WeightsSource, progress: bool = True) -> Path:
    """Fetch ``source``'s weights from torchvision's URL into torchvision's cache; return the file.

    A file already there is kept.  torch writes a temporary file, checks the hash in the
    name and renames it, so an interrupted download leaves no file.  Raises WeightsUnavailable.
    """
    path = source.cache_path
    if path.is_file():
        return path
    import torch

    path.parent.mkdir(parents=True, exist_ok=True)
    prefix = HASH_IN_NAME.search(path.name)
    try:
        torch.hub.download_url_to_file(source.url, str(path), hash_prefix=prefix.group(1) if prefix else None,
                                       progress=progress)
    except (OSError, ValueError, RuntimeError) as exc:  # URLError is an OSError
        raise WeightsUnavailable(f"{source.model} weights could not be downloaded from {source.url}: {exc}") from None
    return path


def describe(path: Path) -> str:
    """A short tag naming a weights file's identity (name, size, modification time) for caches."""
    stat = path.stat()
    return f"{path.stem}-{stat.st_size:x}-{int(stat.st_mtime):x}"
