"""Compose synthetic training images: foreground cut-outs pasted on background crops.

    python -m tools.synth_coco.compose --input IN --output OUT --count 200 [--width 640 --height 480]

``IN`` holds ``backgrounds/*.png|jpg`` and ``foregrounds/<super_category>/<category>/*.png``
(cut-outs with transparency).  Each image is a random crop of a background with 1 to
``--max-foregrounds`` foregrounds pasted by their alpha, each rotated, scaled and
brightened at random (the seed's ranges: 0-359 degrees, 0.5-1.0, 0.7-1.1).  Written:

- ``images/<n>.png|jpg``: the composed images;
- ``masks/<n>.png``: one colour per pasted instance (black: background); later pastes
  cover earlier ones, and an instance covered whole is left out;
- ``mask_definitions.json``: per image its mask file and ``{"(r, g, b)": {category,
  super_category}}``, and the super-categories with their categories;
- ``dataset_info.json``: ``info`` and ``license`` from the flags (``--interactive`` asks).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path

import numpy as np
from PIL import Image, ImageEnhance, UnidentifiedImageError
from tqdm import tqdm

from latte.atomic import atomic_write

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
OUTPUT_TYPES = ("png", "jpg")
ALPHA_THRESHOLD = 200  # a foreground pixel belongs to the instance's mask above this alpha


class ComposeError(ValueError):
    """Input or settings that cannot make a dataset; the message names the file or the setting."""


@dataclass(frozen=True)
class Foreground:
    path: Path
    super_category: str
    category: str


@dataclass(frozen=True)
class ComposeConfig:
    count: int = 100
    width: int = 640
    height: int = 480
    output_type: str = "png"
    max_foregrounds: int = 3
    seed: int | None = None
    rotation: tuple[float, float] = (0.0, 359.0)  # degrees
    scale: tuple[float, float] = (0.5, 1.0)
    brightness: tuple[float, float] = (0.7, 1.1)

    def check(self) -> None:
        if self.output_type not in OUTPUT_TYPES:
            raise ComposeError(f"unknown output type {self.output_type!r}: use one of {', '.join(OUTPUT_TYPES)}")
        if self.count < 1 or self.width < 1 or self.height < 1 or self.max_foregrounds < 1:
            raise ComposeError("--count, --width, --height and --max-foregrounds must be at least 1")
        for name in ("rotation", "scale", "brightness"):
            low, high = getattr(self, name)
            if not low <= high:
                raise ComposeError(f"--{name}: the minimum {low} is above the maximum {high}")
        if self.scale[0] <= 0 or self.brightness[0] < 0:
            raise ComposeError("--scale must be above 0 and --brightness at least 0")


@dataclass
class DatasetInfo:
    description: str = "synthetic instance segmentation dataset"
    url: str = ""
    version: str = "1"
    contributor: str = ""
    year: int = field(default_factory=lambda: date.today().year)
    date_created: str = field(default_factory=lambda: date.today().isoformat())
    license_name: str = ""
    license_url: str = ""

    def to_json(self) -> dict:
        return {
            "info": {"description": self.description, "url": self.url, "version": self.version,
                     "year": self.year, "contributor": self.contributor, "date_created": self.date_created},
            "license": {"id": 0, "name": self.license_name, "url": self.license_url},
        }


def _images_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def find_inputs(input_dir: Path, width: int, height: int) -> tuple[list[Path], list[Foreground]]:
    """List and check the backgrounds and foregrounds under ``input_dir``; raise :class:`ComposeError`."""
    input_dir = Path(input_dir)
    backgrounds_dir, foregrounds_dir = input_dir / "backgrounds", input_dir / "foregrounds"
    for folder in (input_dir, backgrounds_dir, foregrounds_dir):
        if not folder.is_dir():
            raise ComposeError(f"missing folder {folder} (the input needs backgrounds/ and "
                               "foregrounds/<super_category>/<category>/)")
    backgrounds = []
    for path in _images_in(backgrounds_dir):
        try:
            with Image.open(path) as image:
                image.verify()
        except (OSError, UnidentifiedImageError) as exc:
            raise ComposeError(f"background {path} is not a readable image: {exc}") from None
        backgrounds.append(path)
    if not backgrounds:
        raise ComposeError(f"no png or jpg backgrounds in {backgrounds_dir}")
    foregrounds = []
    for super_dir in sorted(p for p in foregrounds_dir.iterdir() if p.is_dir()):
        for category_dir in sorted(p for p in super_dir.iterdir() if p.is_dir()):
            for path in _images_in(category_dir):
                _check_foreground(path, width, height)
                foregrounds.append(Foreground(path, super_dir.name, category_dir.name))
    if not foregrounds:
        raise ComposeError(f"no foreground cut-outs in {foregrounds_dir}/<super_category>/<category>/ "
                           "(png files with transparency)")
    return backgrounds, foregrounds


def _check_foreground(path: Path, width: int, height: int) -> None:
    try:
        with Image.open(path) as image:
            has_alpha = image.mode in ("RGBA", "LA", "PA") or "transparency" in image.info
            rgba = image.convert("RGBA")
    except (OSError, UnidentifiedImageError) as exc:
        raise ComposeError(f"foreground {path} is not a readable image: {exc}") from None
    alpha = np.asarray(rgba)[:, :, 3]
    if not has_alpha or alpha.min() == 255:
        raise ComposeError(f"foreground {path} has no transparency: cut-outs need an alpha channel "
                           "that is transparent around the object")
    if not (alpha > ALPHA_THRESHOLD).any():
        raise ComposeError(f"foreground {path} is transparent everywhere")
    if rgba.width > width or rgba.height > height:
        raise ComposeError(f"foreground {path} ({rgba.width} x {rgba.height}) is larger than the output "
                           f"images ({width} x {height})")


def _background_crop(path: Path, width: int, height: int, rng: random.Random) -> Image.Image:
    with Image.open(path) as image:
        background = image.convert("RGB")
    if background.width < width or background.height < height:  # too small: scaled up to cover
        factor = max(width / background.width, height / background.height)
        background = background.resize((int(np.ceil(background.width * factor)),
                                        int(np.ceil(background.height * factor))), Image.Resampling.BICUBIC)
    left = rng.randint(0, background.width - width)
    top = rng.randint(0, background.height - height)
    return background.crop((left, top, left + width, top + height))


def _transform(foreground: Image.Image, config: ComposeConfig, rng: random.Random) -> Image.Image:
    """Rotate (expanding the canvas), scale and brighten an RGBA cut-out; keep it inside the output."""
    angle = rng.uniform(*config.rotation)
    image = foreground.rotate(angle, resample=Image.Resampling.BICUBIC, expand=True)
    scale = rng.uniform(*config.scale)
    fit = min(1.0, config.width / (image.width * scale), config.height / (image.height * scale))
    size = (max(1, int(image.width * scale * fit)), max(1, int(image.height * scale * fit)))
    image = image.resize(size, Image.Resampling.BICUBIC)
    rgb = ImageEnhance.Brightness(image.convert("RGB")).enhance(rng.uniform(*config.brightness))
    rgb.putalpha(image.getchannel("A"))
    return rgb


def _distinct_colours(n: int, rng: random.Random) -> list[tuple[int, int, int]]:
    """``n`` different non-black colours."""
    colours: set[tuple[int, int, int]] = set()
    while len(colours) < n:
        colour = (rng.randint(1, 255), rng.randint(1, 255), rng.randint(1, 255))
        colours.add(colour)
    return rng.sample(sorted(colours), n)


def pack_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 -> (H, W) uint32 ``r << 16 | g << 8 | b``: one number per colour."""
    return (image[:, :, 0].astype(np.uint32) << 16) | (image[:, :, 1].astype(np.uint32) << 8) | image[:, :, 2]


def unpack_rgb(value) -> tuple[int, int, int]:
    value = int(value)
    return value >> 16, (value >> 8) & 255, value & 255


def colour_key(colour) -> str:
    """The mask definitions' key of a colour: ``"(r, g, b)"``."""
    return "({}, {}, {})".format(*(int(c) for c in colour))


def compose_image(background: Path, chosen: list[Foreground], config: ComposeConfig, rng: random.Random,
                  ) -> tuple[Image.Image, np.ndarray, dict[str, dict]]:
    """One image: the composite RGB image, its (H, W, 3) uint8 colour mask and its colour categories."""
    composite = _background_crop(background, config.width, config.height, rng)
    mask = np.zeros((config.height, config.width, 3), dtype=np.uint8)
    colours = _distinct_colours(len(chosen), rng)
    categories = {}
    for foreground, colour in zip(chosen, colours, strict=True):
        with Image.open(foreground.path) as image:
            cut = _transform(image.convert("RGBA"), config, rng)
        x = rng.randint(0, config.width - cut.width)
        y = rng.randint(0, config.height - cut.height)
        composite.paste(cut, (x, y), cut)
        alpha = np.asarray(cut.getchannel("A")) > ALPHA_THRESHOLD
        mask[y:y + cut.height, x:x + cut.width][alpha] = colour
        categories[colour_key(colour)] = {"category": foreground.category,
                                          "super_category": foreground.super_category}
    present = {colour_key(unpack_rgb(v)) for v in np.unique(pack_rgb(mask)) if v}
    return composite, mask, {k: v for k, v in categories.items() if k in present}


def compose_dataset(input_dir: Path, output_dir: Path, config: ComposeConfig, info: DatasetInfo | None = None,
                    overwrite: bool = False, progress: bool = True) -> dict:
    """Write ``config.count`` images with masks and the two JSON files; return the mask definitions."""
    config.check()
    backgrounds, foregrounds = find_inputs(Path(input_dir), config.width, config.height)
    output_dir = Path(output_dir)
    if output_dir.exists() and any(output_dir.iterdir()) and not overwrite:
        raise ComposeError(f"output folder {output_dir} is not empty (use --overwrite to write into it)")
    for sub in ("images", "masks"):
        (output_dir / sub).mkdir(parents=True, exist_ok=True)
    rng = random.Random(config.seed)
    definitions: dict = {"masks": {}, "super_categories": {}}
    for fg in foregrounds:
        names = definitions["super_categories"].setdefault(fg.super_category, [])
        if fg.category not in names:
            names.append(fg.category)
    digits = max(8, len(str(config.count - 1)))
    for n in tqdm(range(config.count), desc="composing", unit="image", disable=not progress):
        chosen = [rng.choice(foregrounds) for _ in range(rng.randint(1, config.max_foregrounds))]
        image, mask, categories = compose_image(rng.choice(backgrounds), chosen, config, rng)
        name = f"{n:0{digits}d}"
        image_path = f"images/{name}.{config.output_type}"
        if config.output_type == "jpg":
            image.save(output_dir / image_path, quality=95)
        else:  # zlib's fastest level: photos barely shrink more at the default, which is ~5x slower
            image.save(output_dir / image_path, compress_level=1)
        Image.fromarray(mask).save(output_dir / f"masks/{name}.png", compress_level=1)
        definitions["masks"][image_path] = {"mask": f"masks/{name}.png", "color_categories": categories}
    atomic_write(output_dir / "mask_definitions.json", json.dumps(definitions, indent=1).encode())
    atomic_write(output_dir / "dataset_info.json", json.dumps((info or DatasetInfo()).to_json(), indent=1).encode())
    return definitions


def _ask(info: DatasetInfo) -> DatasetInfo:
    """The seed's interactive questions; Enter keeps the value shown."""
    for name, question in (("description", "Description"), ("url", "URL"), ("version", "Version"),
                           ("contributor", "Contributor"), ("year", "Year"), ("license_name", "License name"),
                           ("license_url", "License URL")):
        answer = input(f"{question} [{getattr(info, name)}]: ").strip()
        if answer:
            setattr(info, name, int(answer) if name == "year" else answer)
    return info


def _range(text: str) -> tuple[float, float]:
    low, _, high = text.partition(",")
    try:
        return float(low), float(high or low)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MIN,MAX, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m tools.synth_coco.compose", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--input", type=Path, required=True, help="folder with backgrounds/ and foregrounds/")
    parser.add_argument("--output", type=Path, required=True, help="dataset folder to write")
    parser.add_argument("--count", type=int, default=100, help="images to make (default: 100)")
    parser.add_argument("--width", type=int, default=640, help="image width (default: 640)")
    parser.add_argument("--height", type=int, default=480, help="image height (default: 480)")
    parser.add_argument("--output-type", default="png", help="png or jpg (default: png; masks are always png)")
    parser.add_argument("--max-foregrounds", type=int, default=3, help="at most this many per image (default: 3)")
    parser.add_argument("--seed", type=int, help="random seed, for a repeatable dataset")
    parser.add_argument("--rotation", type=_range, default=(0.0, 359.0), metavar="MIN,MAX",
                        help="rotation in degrees (default: 0,359)")
    parser.add_argument("--scale", type=_range, default=(0.5, 1.0), metavar="MIN,MAX", help="default: 0.5,1.0")
    parser.add_argument("--brightness", type=_range, default=(0.7, 1.1), metavar="MIN,MAX", help="default: 0.7,1.1")
    parser.add_argument("--overwrite", action="store_true", help="write into a folder that is not empty")
    info = parser.add_argument_group("dataset_info.json")
    defaults = DatasetInfo()
    info.add_argument("--description", default=defaults.description)
    info.add_argument("--url", default="")
    info.add_argument("--version", default="1")
    info.add_argument("--contributor", default="")
    info.add_argument("--year", type=int, default=defaults.year)
    info.add_argument("--license-name", default="")
    info.add_argument("--license-url", default="")
    info.add_argument("--interactive", action="store_true", help="ask for these instead (the seed's questions)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    config = ComposeConfig(count=args.count, width=args.width, height=args.height, output_type=args.output_type,
                           max_foregrounds=args.max_foregrounds, seed=args.seed, rotation=args.rotation,
                           scale=args.scale, brightness=args.brightness)
    info = DatasetInfo(description=args.description, url=args.url, version=args.version,
                       contributor=args.contributor, year=args.year, license_name=args.license_name,
                       license_url=args.license_url)
    if args.interactive:
        info = _ask(info)
    try:
        definitions = compose_dataset(args.input, args.output, config, info, overwrite=args.overwrite)
    except ComposeError as exc:
        print(f"compose: {exc}", file=sys.stderr)
        return 2
    instances = sum(len(m["color_categories"]) for m in definitions["masks"].values())
    print(f"{len(definitions['masks'])} images, {instances} instances in {args.output.resolve()}")
    print(f"next: python -m tools.synth_coco.coco_json --dataset {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
