"""Inputs for the synthetic-COCO tests, made in the test: coloured shapes with alpha, noisy backgrounds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw


def make_cutout(path: Path, shape: str, size: tuple[int, int], colour: tuple[int, int, int]) -> Path:
    """An RGBA cut-out: a filled ``shape`` ("box", "disc" or "triangle") on transparency."""
    width, height = size
    image = Image.new("RGBA", size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(image)
    fill = (*colour, 255)
    if shape == "box":
        draw.rectangle([2, 2, width - 3, height - 3], fill=fill)
        draw.rectangle([width // 4, 2, width // 2, height // 3], fill=(40, 40, 40, 255))  # a window
    elif shape == "disc":
        draw.ellipse([1, 1, width - 2, height - 2], fill=fill)
    else:
        draw.polygon([(width // 2, 1), (width - 2, height - 2), (1, height - 2)], fill=fill)
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(path)
    return path


def make_inputs(root: Path, seed: int = 0) -> Path:
    """``root/backgrounds`` (3 noisy gradients) and ``root/foregrounds/vehicle/{truck,rickshaw}``."""
    rng = np.random.default_rng(seed)
    (root / "backgrounds").mkdir(parents=True, exist_ok=True)
    for k in range(3):
        h, w = 200 + 20 * k, 260
        ramp = np.linspace(0, 160, w)[None, :, None] * np.ones((h, 1, 3))
        noise = rng.normal(0, 20, (h, w, 3))
        pixels = np.clip(ramp + noise + 40 * k, 0, 255).astype(np.uint8)
        Image.fromarray(pixels).save(root / "backgrounds" / f"bg{k}.jpg")
    for k in range(2):
        make_cutout(root / "foregrounds" / "vehicle" / "truck" / f"t{k}.png", "box", (48 + 8 * k, 28), (200, 40, 40))
        make_cutout(root / "foregrounds" / "vehicle" / "rickshaw" / f"r{k}.png", "triangle", (30, 30 + 6 * k),
                    (40, 200, 60))
    return root
