"""The torchvision models for real: Mask R-CNN and Inception v3 built here with random weights,
saved as files, loaded through the loaders the app uses, run, and served by the routes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import wire
from synthetic_data import SYN_SEQ

from latte.labels.classes import KEYWORDS, keyword_label
from latte.segmentation.classifier import IMAGENET_CATEGORIES, build_inception, load_classifier
from latte.segmentation.maskrcnn import (
    COCO_CATEGORIES,
    MaskRCNNConfig,
    MaskRCNNSegmenter,
    build_maskrcnn,
    load_maskrcnn,
    read_checkpoint,
    save_checkpoint,
)
from latte.segmentation.precomputed import load_instances
from latte.segmentation.sources import ModelSlot, SegmentationUnavailable, segment_frame
from latte.segmentation.weights import CheckpointError, WeightsUnavailable

SMALL = MaskRCNNConfig(min_size=192, max_size=640, box_detections_per_img=20)


def _biased_maskrcnn(class_names, favourite: str, config: MaskRCNNConfig = SMALL):
    """A random Mask R-CNN whose box classifier calls every proposal ``favourite`` (score ~1)."""
    torch.manual_seed(0)
    model = build_maskrcnn(class_names, config)
    with torch.no_grad():
        head = model.roi_heads.box_predictor.cls_score
        head.weight.zero_()
        head.bias.zero_()
        head.bias[class_names.index(favourite)] = 20.0
    return model


@pytest.fixture(scope="module")
def maskrcnn_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("weights") / "maskrcnn.pth"
    save_checkpoint(path, _biased_maskrcnn(COCO_CATEGORIES, "car"), COCO_CATEGORIES, SMALL)
    return path


@pytest.fixture(scope="module")
def classifier_file(tmp_path_factory):
    torch.manual_seed(0)
    model = build_inception(init_weights=True)
    with torch.no_grad():  # the top class matches no keyword, the second does: the seed's walk down the list
        model.fc.weight.zero_()
        model.fc.bias.zero_()
        model.fc.bias[IMAGENET_CATEGORIES.index("tabby")] = 6.0
        model.fc.bias[IMAGENET_CATEGORIES.index("sports car")] = 5.0
    path = tmp_path_factory.mktemp("weights") / "inception.pth"
    torch.save(model.state_dict(), path)  # torchvision's own format: a plain state dict
    return path


def _image(seed=0, shape=(180, 320)):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 255, (*shape, 3), dtype=np.uint8)


def test_maskrcnn_checkpoint_loads_and_answers_in_the_instance_format(maskrcnn_file):
    segmenter = load_maskrcnn(maskrcnn_file, min_score=0.85, device="cpu")
    assert segmenter.model.transform.min_size == (192,) and segmenter.class_names == COCO_CATEGORIES
    image = _image()
    instances = segmenter.segment(image)
    assert 0 < len(instances) <= 20
    for inst in instances:
        assert inst.mask.shape == image.shape[:2] and inst.mask.dtype == bool and inst.mask.any()
        assert inst.class_name == "car" and keyword_label(inst.class_name) == "Car"
        assert 0.85 <= inst.score <= 1.0
        left, top, right, bottom = inst.box
        assert 0 <= left < right <= image.shape[1] and 0 <= top < bottom <= image.shape[0]
    assert segmenter.segment(image)[0].score == instances[0].score  # eval mode: deterministic


def test_a_plain_torchvision_state_dict_reads_as_coco_with_its_settings(tmp_path):
    model = build_maskrcnn(COCO_CATEGORIES)
    torch.save(model.state_dict(), tmp_path / "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth")
    state, names, config, _ = read_checkpoint(tmp_path / "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth")
    assert names == COCO_CATEGORIES and config.min_size == 800 and config.batchnorm_eps == 0.0
    assert set(state) == set(model.state_dict())


def test_bad_weights_files_are_named_errors(tmp_path):
    with pytest.raises(WeightsUnavailable, match="is not a file"):
        load_maskrcnn(tmp_path / "missing.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a pickle")
    with pytest.raises(CheckpointError, match="not a readable"):
        load_maskrcnn(tmp_path / "junk.pth")
    torch.save({"weight": torch.zeros(3)}, tmp_path / "other.pth")
    with pytest.raises(CheckpointError, match="not a Mask R-CNN"):
        load_maskrcnn(tmp_path / "other.pth")
    with pytest.raises(WeightsUnavailable, match="LATTE_MASKRCNN_WEIGHTS"):
        load_maskrcnn(None)  # no cache in this test's TORCH_HOME, no download allowed


def test_weights_come_from_the_environment_variable(maskrcnn_file, monkeypatch):
    monkeypatch.setenv("LATTE_MASKRCNN_WEIGHTS", str(maskrcnn_file))
    assert load_maskrcnn(None, device="cpu").class_names == COCO_CATEGORIES


def test_model_results_are_cached_on_disk(maskrcnn_file, tmp_path):
    calls = []

    class Counting(MaskRCNNSegmenter):
        def segment(self, image):
            calls.append(1)
            return super().segment(image)

    segmenter = load_maskrcnn(maskrcnn_file, device="cpu")
    slot = ModelSlot(lambda: Counting(segmenter.model, segmenter.class_names, 0.85, "cpu", tag="rand"))
    image = _image(1)
    first = segment_frame(tmp_path / "seq", "000001", image, "auto", slot, tmp_path / "cache")
    again = segment_frame(tmp_path / "seq", "000001", image, "auto", slot, tmp_path / "cache")
    assert first.source == again.source == "maskrcnn" and not first.cached and again.cached
    assert len(calls) == 1 and len(again.instances) == len(first.instances) > 0
    for a, b in zip(first.instances, again.instances, strict=True):
        assert np.array_equal(a.mask, b.mask) and a.class_name == b.class_name and abs(a.score - b.score) < 1e-4
    with pytest.raises(SegmentationUnavailable, match="no instance masks file"):
        segment_frame(tmp_path / "seq", "000001", image, "masks", slot, tmp_path / "cache")


def test_a_failed_load_is_remembered_then_retried():
    tries = []

    def loader():
        tries.append(1)
        raise WeightsUnavailable("none")

    slot = ModelSlot(loader, retry_s=3600)
    for _ in range(3):
        with pytest.raises(WeightsUnavailable):
            slot.get()
    assert len(tries) == 1
    slot = ModelSlot(loader, retry_s=0)
    for _ in range(2):
        with pytest.raises(WeightsUnavailable):
            slot.get()
    assert len(tries) == 3


def test_seed_keywords_map_as_its_table_says():
    table = {"car": "Car", "van": "Van", "minivan": "Van", "bus": "Van", "minibus": "Van", "truck": "Truck",
             "person": "Pedestrian", "man": "Pedestrian", "woman": "Pedestrian", "walker": "Pedestrian",
             "pedestrian": "Pedestrian", "cyclist": "Cyclist", "motorcyclist": "Cyclist", "bicyclist": "Cyclist",
             "bicycle": "Cyclist", "motorcycle": "Cyclist", "bike": "Cyclist", "motorbike": "Cyclist",
             "unicycle": "Cyclist", "rickshaw": "Cyclist"}
    assert KEYWORDS == table
    for word, label in table.items():
        assert keyword_label(word) == label and keyword_label(word.upper()) == label


def test_keywords_on_torchvisions_imagenet_and_coco_names():
    expect = {"sports car": "Car", "passenger car": "Car", "minivan": "Van", "minibus": "Van",
              "school bus": "Van", "trolleybus": None, "police van": "Van", "moving van": "Van",
              "trailer truck": "Truck", "garbage truck": "Truck", "tow truck": "Truck", "fire engine": None,
              "mountain bike": "Cyclist", "unicycle": "Cyclist", "tricycle": None, "moped": None,
              "streetcar": None, "tabby": None, "goldfish": None, "jinrikisha": None}
    for name, label in expect.items():
        assert name in IMAGENET_CATEGORIES, name  # real ImageNet class strings, as torchvision ships them
        assert keyword_label(name) == label, name
    mapped = {n: keyword_label(n) for n in COCO_CATEGORIES if keyword_label(n)}
    assert mapped == {"person": "Pedestrian", "bicycle": "Cyclist", "car": "Car", "motorcycle": "Cyclist",
                      "bus": "Van", "truck": "Truck"}
    assert keyword_label("sports car, sport car") == "Car"  # the long form: split on commas and spaces


def test_crop_classifier_walks_the_top_classes(classifier_file):
    classifier = load_classifier(classifier_file, device="cpu")
    result = classifier.classify(_image(2, (40, 90)))
    assert [n for n, _ in result.top[:2]] == ["tabby", "sports car"]
    assert result.label == "Car" and result.class_name == "sports car" and 0 < result.score < result.top[0][1]
    with pytest.raises(WeightsUnavailable, match="LATTE_CLASSIFIER_WEIGHTS"):
        load_classifier(None)


# --- the routes --------------------------------------------------------------------------------


@pytest.fixture()
def unmasked_drive(tmp_path):
    from latte.synthetic import make_sequence, write_raw_sequence

    drive = write_raw_sequence(make_sequence(seed=2, n_frames=1), tmp_path / "d")
    truth = json.loads((drive / "truth" / "0000000000.json").read_text())
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    return drive, truth


def _client(tmp_path, drive, **config):
    from app import create_app

    return create_app({"DATA_DIR": str(drive.parent.parent), "ANNOTATIONS_DIR": str(tmp_path / "a"),
                       "DEVICE": "cpu", **config}).test_client()


def test_segmentation_route_runs_the_model_where_a_frame_has_no_masks(tmp_path, maskrcnn_file, unmasked_drive):
    drive, _ = unmasked_drive
    client = _client(tmp_path, drive, MASKRCNN_WEIGHTS=str(maskrcnn_file))
    base = f"/api/frames/{drive.name}/0000000000"
    body = client.post(f"{base}/segmentation", json={}).get_json()
    assert body["source"] == "maskrcnn" and body["instances"]
    assert {i["class_name"] for i in body["instances"]} == {"car"} and {i["label"] for i in body["instances"]} == {
        "Car"}
    assert len(wire.ids(body["point_instances"])) == int(client.get(f"{base}/points").headers["X-Point-Count"])
    assert client.get(body["masked_image_url"]).data[:4] == b"\x89PNG"
    cached = list((tmp_path / "a" / ".cache" / "segmentation" / drive.name).glob("*/0000000000.json"))
    assert len(cached) == 1 and len(load_instances(cached[0], (1242, 375))) == len(body["instances"])
    assert client.post(f"{base}/segmentation", json={"source": "masks"}).status_code == 503
    assert client.post(f"{base}/segmentation", json={"source": "sideways"}).status_code == 400


def test_masks_win_over_the_model_unless_asked(client, app, tmp_path, maskrcnn_file):
    app.config["MASKRCNN_WEIGHTS"] = str(maskrcnn_file)
    base = f"/api/frames/{SYN_SEQ}/0000000000"
    assert client.post(f"{base}/segmentation", json={}).get_json()["source"] == "masks"
    asked = client.post(f"{base}/segmentation", json={"source": "maskrcnn"}).get_json()
    assert asked["source"] == "maskrcnn" and {i["class_name"] for i in asked["instances"]} == {"car"}


def test_broken_weights_give_503_and_the_rest_works(tmp_path, unmasked_drive):
    drive, _ = unmasked_drive
    (tmp_path / "junk.pth").write_bytes(b"junk")
    client = _client(tmp_path, drive, MASKRCNN_WEIGHTS=str(tmp_path / "junk.pth"))
    r = client.post(f"/api/frames/{drive.name}/0000000000/segmentation")
    assert r.status_code == 503 and "junk.pth" in r.get_json()["detail"]
    assert client.get(f"/api/frames/{drive.name}/0000000000/ground").status_code == 200


def test_label_route_falls_back_to_the_crop_classifier(tmp_path, classifier_file, unmasked_drive):
    drive, truth = unmasked_drive
    client = _client(tmp_path, drive, CLASSIFIER_WEIGHTS=str(classifier_file))
    ids = np.load(drive / "truth" / "0000000000_point_ids.npy")
    obj = max((o for o in truth["objects"] if o["label"] == "Pedestrian"), key=lambda o: (ids == o["id"]).sum())
    box = {"id": "p", "center": obj["center"], "size": obj["size"], "yaw": obj["yaw"]}
    body = client.post(f"/api/frames/{drive.name}/0000000000/label", json={"box": box}).get_json()
    # No masks and no Mask R-CNN: the classifier names the crop (its random weights say "sports car").
    assert body["label"] == "Car" and body["source"] == "classifier" and body["class_name"] == "sports car"
    assert body["in_fov"] and body["crop_url"].startswith("data:image/jpeg") and "segmentation" in body["unavailable"]
    assert [t["class_name"] for t in body["classifier_top"][:2]] == ["tabby", "sports car"]
    bare = _client(tmp_path, drive)
    r = bare.post(f"/api/frames/{drive.name}/0000000000/label", json={"box": box})
    assert r.status_code == 503 and "LATTE_CLASSIFIER_WEIGHTS" in r.get_json()["detail"]


def test_prelabel_writes_masks_files_and_resumes(tmp_path, maskrcnn_file, capsys):
    from latte.cli import main
    from latte.dataset import Dataset
    from latte.prelabel import prelabel_sequence
    from latte.synthetic import make_sequence, write_raw_sequence

    drive = write_raw_sequence(make_sequence(seed=4, n_frames=3), tmp_path / "d")
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    dataset = Dataset.discover(tmp_path / "d")
    segmenter = load_maskrcnn(maskrcnn_file, device="cpu")

    def interrupt(frame_id):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # stopped after the first frame: that one is saved whole
        prelabel_sequence(dataset, drive.name, segmenter, progress=False, on_frame=interrupt)
    assert sorted(p.name for p in (drive / "instances").iterdir()) == ["0000000000.json"]
    first = (drive / "instances" / "0000000000.json").read_bytes()
    assert main(["prelabel", "--data", str(tmp_path / "d"), "--maskrcnn-weights", str(maskrcnn_file),
                 "--device", "cpu"]) == 0
    out = capsys.readouterr().out
    assert "2 frame(s) segmented" in out and "1 already done" in out
    assert (drive / "instances" / "0000000000.json").read_bytes() == first
    written = load_instances(drive / "instances" / "0000000002.json", (1242, 375))
    assert written and {i.class_name for i in written} == {"car"} and min(i.score for i in written) >= 0.85
    client = _client(tmp_path, drive)  # no weights at all now: the files are the frame's masks
    body = client.post(f"/api/frames/{drive.name}/0000000002/segmentation").get_json()
    assert body["source"] == "masks" and len(body["instances"]) == len(written)
    assert main(["prelabel", "--data", str(tmp_path / "d")]) == 2
    assert "LATTE_MASKRCNN_WEIGHTS" in capsys.readouterr().err
