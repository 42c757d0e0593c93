"""Synthetic COCO composition and COCO JSON creation (tools/synth_coco)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from pycocotools import mask as coco_mask
from synth_inputs import make_cutout, make_inputs

from tools.detection.data import load_coco
from tools.synth_coco.coco_json import CocoJsonError, create_coco, split_colours
from tools.synth_coco.coco_json import main as coco_main
from tools.synth_coco.compose import ComposeConfig, ComposeError, compose_dataset
from tools.synth_coco.compose import main as compose_main

SMALL = ComposeConfig(count=12, width=160, height=120, seed=3)


def _read(path):
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


@pytest.fixture()
def inputs(tmp_path):
    return make_inputs(tmp_path / "in")


def test_compose_writes_images_masks_and_definitions(inputs, tmp_path):
    out = tmp_path / "out"
    definitions = compose_dataset(inputs, out, SMALL, progress=False)
    assert sorted(p.name for p in out.iterdir()) == ["dataset_info.json", "images", "mask_definitions.json", "masks"]
    assert definitions == json.loads((out / "mask_definitions.json").read_text())
    assert definitions["super_categories"] == {"vehicle": ["rickshaw", "truck"]}
    assert len(definitions["masks"]) == 12
    for image_path, entry in definitions["masks"].items():
        with Image.open(out / image_path) as image, Image.open(out / entry["mask"]) as mask_image:
            size, mask = image.size, np.asarray(mask_image.convert("RGB"))
        assert size == (160, 120) and mask.shape == (120, 160, 3)
        colours = {"({}, {}, {})".format(*c) for c in split_colours(mask)}
        assert colours == set(entry["color_categories"])  # every colour defined, every definition drawn
        assert 1 <= len(colours) <= 3
    info = json.loads((out / "dataset_info.json").read_text())
    assert set(info) == {"info", "license"} and info["license"]["id"] == 0
    again = compose_dataset(inputs, tmp_path / "again", SMALL, progress=False)
    assert again == definitions  # the seed makes it repeatable
    assert (_read(tmp_path / "again" / "images" / "00000004.png") == _read(out / "images" / "00000004.png")).all()


def test_pasted_pixels_are_the_foregrounds_and_brightness_varies(inputs, tmp_path):
    config = ComposeConfig(count=6, width=160, height=120, seed=5, rotation=(0, 0), scale=(1, 1), max_foregrounds=1)
    compose_dataset(inputs, tmp_path / "out", config, progress=False)
    means = []
    for k in range(6):
        image = _read(tmp_path / "out" / "images" / f"{k:08d}.png").astype(int)
        mask = split_colours(_read(tmp_path / "out" / "masks" / f"{k:08d}.png"))
        (instance,) = mask.values()
        pixels = image[instance]
        red = (pixels[:, 0] > pixels[:, 1] + 40).mean()
        green = (pixels[:, 1] > pixels[:, 0] + 40).mean()
        assert max(red, green) > 0.6  # the instance's pixels are the cut-out's colour (or its dark window)
        means.append(pixels.max(axis=1).mean())
    assert np.ptp(means) > 5  # brightness 0.7-1.1 at random


def test_coco_json_round_trips_through_pycocotools(inputs, tmp_path):
    out = tmp_path / "out"
    definitions = compose_dataset(inputs, out, ComposeConfig(count=20, width=160, height=120, seed=1), progress=False)
    assert coco_main(["--dataset", str(out)]) == 0
    coco = load_coco(out / "coco_instances.json")
    doc = json.loads((out / "coco_instances.json").read_text())
    assert [(c["id"], c["name"]) for c in doc["categories"]] == [(1, "rickshaw"), (2, "truck")]
    assert {"info", "licenses", "images", "annotations", "categories"} <= set(doc)
    ious = []
    for img in doc["images"]:
        image_path = f"images/{img['file_name']}"
        entry = definitions["masks"][image_path]
        colours = split_colours(_read(out / entry["mask"]))
        by_category = {}
        for colour, m in colours.items():
            by_category.setdefault(entry["color_categories"]["({}, {}, {})".format(*colour)]["category"], []).append(m)
        for ann in coco.loadAnns(coco.getAnnIds(imgIds=img["id"])):
            assert ann["iscrowd"] == 0 and ann["area"] > 0 and len(ann["bbox"]) == 4
            decoded = coco.annToMask(ann).astype(bool)
            name = coco.loadCats(ann["category_id"])[0]["name"]
            best = max((decoded & m).sum() / (decoded | m).sum() for m in by_category[name])
            ious.append(best)
    assert len(ious) >= 20 and min(ious) >= 0.9, (len(ious), min(ious))


def test_polygons_of_a_known_shape():
    mask = np.zeros((50, 60), dtype=bool)
    mask[10:30, 5:45] = True
    mask[40:45, 50:55] = True  # two parts: two polygons
    doc_masks = np.zeros((50, 60, 3), dtype=np.uint8)
    doc_masks[mask] = (10, 20, 30)
    (colour, split), = split_colours(doc_masks).items()
    assert colour == (10, 20, 30) and np.array_equal(split, mask)
    from tools.synth_coco.coco_json import mask_polygons

    segmentation, shape = mask_polygons(mask)
    assert len(segmentation) == 2 and all(len(p) >= 6 for p in segmentation)
    rle = coco_mask.merge(coco_mask.frPyObjects(segmentation, 50, 60))
    decoded = coco_mask.decode(rle).astype(bool)
    assert (decoded & mask).sum() / (decoded | mask).sum() > 0.9


def test_a_mask_colour_missing_from_the_definitions_is_listed(inputs, tmp_path):
    out = tmp_path / "out"
    compose_dataset(inputs, out, SMALL, progress=False)
    mask_path = out / "masks" / "00000002.png"
    mask = _read(mask_path).copy()
    mask[:3, :3] = (1, 2, 3)
    Image.fromarray(mask).save(mask_path)
    with pytest.raises(CocoJsonError, match=r"masks/00000002.png: \(1, 2, 3\)"):
        create_coco(out, progress=False)


def _error(tmp_path, inputs, capsys, *extra):
    code = compose_main(["--input", str(inputs), "--output", str(tmp_path / "o"), "--count", "2",
                         "--width", "160", "--height", "120", *extra])
    return code, capsys.readouterr().err


def test_compose_errors_are_clear(tmp_path, inputs, capsys):
    assert compose_main(["--input", str(tmp_path / "nowhere"), "--output", str(tmp_path / "o")]) == 2
    assert "missing folder" in capsys.readouterr().err
    code, err = _error(tmp_path, inputs, capsys, "--output-type", "gif")
    assert code == 2 and "unknown output type 'gif'" in err
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "keep.txt").write_text("mine")
    code, err = _error(tmp_path, inputs, capsys)
    assert code == 2 and "is not empty" in err and (tmp_path / "o" / "keep.txt").read_text() == "mine"
    code, _ = _error(tmp_path, inputs, capsys, "--overwrite")
    assert code == 0 and (tmp_path / "o" / "keep.txt").exists()


def test_bad_inputs_are_named(tmp_path):
    root = make_inputs(tmp_path / "in")
    opaque = root / "foregrounds" / "vehicle" / "truck" / "opaque.png"
    Image.new("RGB", (20, 10), (255, 0, 0)).save(opaque)
    with pytest.raises(ComposeError, match="opaque.png has no transparency"):
        compose_dataset(root, tmp_path / "o", SMALL, progress=False)
    opaque.unlink()
    big = make_cutout(root / "foregrounds" / "vehicle" / "truck" / "big.png", "box", (200, 50), (9, 9, 9))
    with pytest.raises(ComposeError, match=r"big.png \(200 x 50\) is larger than the output images \(160 x 120\)"):
        compose_dataset(root, tmp_path / "o", SMALL, progress=False)
    big.unlink()
    for bg in (root / "backgrounds").iterdir():
        bg.unlink()
    with pytest.raises(ComposeError, match="no png or jpg backgrounds"):
        compose_dataset(root, tmp_path / "o", SMALL, progress=False)
    empty = make_inputs(tmp_path / "in2")
    for fg in (empty / "foregrounds").rglob("*.png"):
        fg.unlink()
    with pytest.raises(ComposeError, match="no foreground cut-outs"):
        compose_dataset(empty, tmp_path / "o", SMALL, progress=False)
    (empty / "backgrounds" / "broken.png").write_bytes(b"not an image")
    with pytest.raises(ComposeError, match="broken.png is not a readable image"):
        compose_dataset(empty, tmp_path / "o", SMALL, progress=False)


def test_jpg_output_and_the_interactive_questions(inputs, tmp_path, monkeypatch, capsys):
    answers = iter(["Rickshaw set", "", "2", "RAM", "2020", "Train License", ""])
    monkeypatch.setattr("builtins.input", lambda prompt: next(answers))
    out = tmp_path / "o"
    code = compose_main(["--input", str(inputs), "--output", str(out), "--count", "3", "--width", "160",
                         "--height", "120", "--output-type", "jpg", "--interactive", "--license-url", "http://x"])
    assert code == 0 and "3 images" in capsys.readouterr().out
    info = json.loads((out / "dataset_info.json").read_text())
    assert info["info"]["description"] == "Rickshaw set" and info["info"]["version"] == "2"
    assert info["info"]["year"] == 2020 and info["license"] == {"id": 0, "name": "Train License", "url": "http://x"}
    assert sorted(p.suffix for p in (out / "images").iterdir()) == [".jpg"] * 3
    assert sorted(p.suffix for p in (out / "masks").iterdir()) == [".png"] * 3  # masks stay lossless
    assert coco_main(["--dataset", str(out)]) == 0
    doc = json.loads((out / "coco_instances.json").read_text())
    assert doc["info"]["contributor"] == "RAM" and doc["licenses"][0]["name"] == "Train License"
    assert all(img["file_name"].endswith(".jpg") for img in doc["images"])
