"""Mask R-CNN retraining end to end on CPU: compose, COCO JSON, train, resume, evaluate, load in the app."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch
import wire
from synth_inputs import make_inputs

from latte.labels.classes import keyword_label
from latte.segmentation.base import Instance
from latte.segmentation.maskrcnn import COCO_CATEGORIES, build_maskrcnn, load_maskrcnn, read_checkpoint, save_checkpoint
from latte.segmentation.weights import WeightsUnavailable
from tools.detection.data import CocoDataError, CocoInstances
from tools.detection.evaluate import evaluate
from tools.detection.infer import infer_folder
from tools.detection.train import TrainConfig, TrainingError, build_start, train
from tools.synth_coco.coco_json import main as coco_main
from tools.synth_coco.compose import ComposeConfig, compose_dataset


@pytest.fixture(scope="module", autouse=True)
def two_threads():
    """A few steps of training, and what the model then finds, depend on how torch splits its sums
    over threads: the same two threads on every machine (CI's default here), whatever its cores."""
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    compose_dataset(make_inputs(root / "in"), root / "set", ComposeConfig(count=20, width=128, height=96, seed=2),
                    progress=False)
    assert coco_main(["--dataset", str(root / "set")]) == 0
    return root / "set"


def _config(dataset, output, **kw):
    base = dict(train_images=dataset / "images", train_annotations=dataset / "coco_instances.json",
                val_images=dataset / "images", val_annotations=dataset / "coco_instances.json", output=output,
                start="scratch", epochs_heads=1, epochs_all=1, lr=0.01, min_size=96, max_size=128,
                steps_per_epoch=10, val_steps=3, device="cpu", progress=False)
    return TrainConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def trained(dataset, tmp_path_factory):
    output = tmp_path_factory.mktemp("run")
    return train(_config(dataset, output)), output


def test_training_loss_falls_and_every_epoch_is_logged(trained):
    result, output = trained
    losses = result.step_losses
    assert len(losses) == 20 and all(np.isfinite(losses))
    assert np.mean(losses[-5:]) < 0.7 * np.mean(losses[:5]), losses
    assert [e["stage"] for e in result.epochs] == ["heads", "all"]
    for name in ("epoch_001.pth", "epoch_002.pth", "last.pth", "loss_curve.png", "losses.csv", "epochs.csv"):
        assert (output / name).is_file(), name
    assert (output / "loss_curve.png").read_bytes()[:4] == b"\x89PNG"
    with (output / "losses.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 20 and {r["stage"] for r in rows} == {"heads", "all"}
    assert float(rows[-1]["lr"]) == pytest.approx(0.001)  # stage 2 at a tenth
    assert any(p.name.startswith("events.out.tfevents") for p in (output / "tensorboard").iterdir())


def test_the_checkpoint_loads_as_the_apps_segmenter(trained, dataset, tmp_path):
    _, output = trained
    _, names, config, data = read_checkpoint(output / "last.pth")
    assert names == ("__background__", "rickshaw", "truck") and config.min_size == 96 and data["epoch"] == 2
    assert config.anchor_sizes == (8, 16, 32, 64, 128) and config.box_batch_size_per_image == 32
    assert (config.box_nms_thresh, config.box_positive_fraction, config.rpn_post_nms_top_n_test) == (0.3, 0.33, 500)
    segmenter = load_maskrcnn(output / "last.pth", min_score=0.0, device="cpu")
    assert segmenter.model.roi_heads.nms_thresh == 0.3 and segmenter.model.rpn._post_nms_top_n["testing"] == 500
    # What a model trained for a few steps finds depends on the CPU's rounding (on one machine
    # nothing): the wiring is checked with the trained checkpoint's heads set to known answers.
    decided = _with_decided_heads(output / "last.pth", "truck", tmp_path / "decided.pth")
    segmenter = load_maskrcnn(decided, min_score=0.5, device="cpu")
    sample, _ = CocoInstances(dataset / "images", dataset / "coco_instances.json")[0]
    image = (sample.permute(1, 2, 0).numpy() * 255).astype(np.uint8)
    instances = segmenter.segment(image)
    assert instances and {i.class_name for i in instances} == {"truck"}
    assert all(i.mask.shape == image.shape[:2] and i.mask.any() for i in instances)
    assert keyword_label("rickshaw") == "Cyclist" and keyword_label("truck") == "Truck"  # the seed's table

    from app import create_app
    from latte.synthetic import make_sequence, write_raw_sequence

    drive = write_raw_sequence(make_sequence(seed=2, n_frames=1), tmp_path / "d")
    for f in (drive / "instances").glob("*.json"):
        f.unlink()
    client = create_app({"DATA_DIR": str(tmp_path / "d"), "ANNOTATIONS_DIR": str(tmp_path / "a"), "DEVICE": "cpu",
                         "MASKRCNN_WEIGHTS": str(decided), "MIN_SCORE": 0.5}).test_client()
    body = client.post(f"/api/frames/{drive.name}/0000000000/segmentation").get_json()
    n = int(client.get(f"/api/frames/{drive.name}/0000000000/points").headers["X-Point-Count"])
    point_instances = wire.ids(body["point_instances"])
    assert body["source"] == "maskrcnn" and len(point_instances) == n  # one id per point
    assert body["instances"] and {(i["class_name"], i["label"]) for i in body["instances"]} == {("truck", "Truck")}
    assert -1 <= point_instances.min() and point_instances.max() < len(body["instances"])


def _with_decided_heads(checkpoint, favourite, path):
    """``checkpoint`` with its box head calling every proposal ``favourite`` (score ~1), its box
    regression off and its mask head filling each box: outputs that no float rounding changes."""
    state, names, config, _ = read_checkpoint(checkpoint)
    model = build_maskrcnn(names, config)
    model.load_state_dict(state)
    with torch.no_grad():
        for layer in (model.roi_heads.box_predictor.cls_score, model.roi_heads.box_predictor.bbox_pred,
                      model.roi_heads.mask_predictor.mask_fcn_logits):
            layer.weight.zero_()
            layer.bias.zero_()
        model.roi_heads.box_predictor.cls_score.bias[names.index(favourite)] = 20.0
        model.roi_heads.mask_predictor.mask_fcn_logits.bias.fill_(10.0)
    return save_checkpoint(path, model, names, config)


def test_resume_goes_on_from_the_last_epoch(trained, dataset, tmp_path):
    _, output = trained
    run = tmp_path / "run"
    run.mkdir()
    for name in ("last.pth", "losses.csv", "epochs.csv"):
        (run / name).write_bytes((output / name).read_bytes())
    result = train(_config(dataset, run, start="last", epochs_all=2, steps_per_epoch=3, tensorboard=False))
    assert [e["epoch"] for e in result.epochs] == [3]
    with (run / "epochs.csv").open() as handle:
        assert [r["epoch"] for r in csv.DictReader(handle)] == ["1", "2", "3"]
    with pytest.raises(TrainingError, match="nothing left"):
        train(_config(dataset, run, start="last", epochs_all=2, tensorboard=False))
    with pytest.raises(TrainingError, match="no checkpoint"):
        train(_config(dataset, tmp_path / "empty", start="last"))


def test_coco_start_gets_new_heads_and_heads_stage_keeps_the_backbone(dataset, tmp_path):
    torch.manual_seed(1)
    coco = build_maskrcnn(COCO_CATEGORIES)
    torch.save(coco.state_dict(), tmp_path / "coco.pth")  # torchvision's format
    config = _config(dataset, tmp_path / "run", start="coco", weights=tmp_path / "coco.pth", epochs_all=0,
                     steps_per_epoch=2, tensorboard=False)
    result = train(config)
    state, names, model_config, _ = read_checkpoint(result.checkpoint)
    assert names == ("__background__", "rickshaw", "truck") and model_config.batchnorm_eps == 0.0
    assert state["roi_heads.box_predictor.cls_score.weight"].shape[0] == 3
    assert state["roi_heads.mask_predictor.mask_fcn_logits.weight"].shape[0] == 3
    source = coco.state_dict()
    body = [k for k in state if k.startswith("backbone.body.") and k.endswith("weight")]
    assert body and all(torch.equal(state[k], source[k]) for k in body)  # stage 1 trains the heads only
    fpn = "backbone.fpn.layer_blocks.0.0.weight"
    assert not torch.equal(state[fpn], source[fpn])  # ...which the FPN is part of
    with pytest.raises(WeightsUnavailable, match="--coco-weights FILE or the LATTE_MASKRCNN_WEIGHTS"):
        train(_config(dataset, tmp_path / "r2", start="coco"))


def test_imagenet_start_loads_the_backbone(dataset, tmp_path):
    from torchvision.models import resnet50

    torch.manual_seed(2)
    backbone = resnet50()
    torch.save(backbone.state_dict(), tmp_path / "resnet50.pth")
    model, config, first, _ = build_start(_config(dataset, tmp_path, start="imagenet",
                                                  weights=tmp_path / "resnet50.pth"), ["__background__", "a", "b"])
    assert first == 0 and config.frozen_batchnorm
    assert torch.equal(model.backbone.body.layer4[0].conv1.weight, backbone.layer4[0].conv1.weight)
    with pytest.raises(TrainingError, match="unknown start"):
        build_start(_config(dataset, tmp_path, start="sideways"), ["__background__", "a"])


class _Oracle:
    """A 'model' answering the ground truth (or the wrong class): checks the metric code."""

    def __init__(self, dataset, wrong=False):
        self.data, self.wrong, self.min_score, self.k = dataset, wrong, 0.0, 0

    def segment(self, image):
        _, target = self.data[self.k]
        self.k += 1
        out = []
        for label, mask in zip(target["labels"], target["masks"], strict=True):
            name = self.data.class_names[int(label)]
            if self.wrong:
                name = "truck" if name == "rickshaw" else "rickshaw"
            m = mask.numpy().astype(bool)
            ys, xs = np.nonzero(m)
            out.append(Instance(m, name, 0.99, (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)))
        return out


def test_evaluation_metrics(dataset, tmp_path):
    data = CocoInstances(dataset / "images", dataset / "coco_instances.json", max_instances=10**6)
    annotations = dataset / "coco_instances.json"
    report = evaluate(_Oracle(data), dataset / "images", annotations, tmp_path / "e", progress=False)
    assert report["precision"] == report["recall"] == 1.0 and report["mask_AP50"] > 0.99
    assert report["mask_AP"] > 0.95 and report["box_AP"] > 0.95
    counts = np.array(report["confusion"]["counts"])
    assert counts.trace() == report["instances"] and counts.sum() == report["instances"]
    assert (tmp_path / "e" / "confusion_matrix.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "e" / "evaluation.json").read_text())["recall"] == 1.0
    wrong = evaluate(_Oracle(data, wrong=True), dataset / "images", dataset / "coco_instances.json", tmp_path / "w",
                     progress=False)
    assert wrong["precision"] == 0.0 and np.array(wrong["confusion"]["counts"]).trace() == 0


def test_infer_writes_masked_images(trained, dataset, tmp_path):
    _, output = trained
    segmenter = load_maskrcnn(output / "last.pth", min_score=0.0, device="cpu")
    found = infer_folder(segmenter, dataset / "images", tmp_path / "masked", progress=False)
    assert len(found) == 20
    assert (tmp_path / "masked" / "00000000.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "masked" / "instances" / "00000000.json").read_text())["images"][0]["width"] == 128
    with pytest.raises(CocoDataError, match="does not exist"):
        CocoInstances(tmp_path / "nowhere", dataset / "coco_instances.json")


def test_the_command_line(dataset, tmp_path, capsys):
    from tools.detection.train import main

    common = ["--train-images", str(dataset / "images"), "--train-annotations", str(dataset / "coco_instances.json"),
              "--output", str(tmp_path / "run"), "--min-size", "96", "--max-size", "128", "--device", "cpu",
              "--epochs-heads", "0", "--epochs-all", "1", "--steps-per-epoch", "2", "--no-tensorboard", "--offline"]
    with pytest.raises(SystemExit):
        main([*common, "--resume", "--coco-weights", str(tmp_path / "x.pth")])
    assert "one start at a time" in capsys.readouterr().err
    assert main(common) == 0  # no weights given: from scratch
    assert "classes ['rickshaw', 'truck']" in capsys.readouterr().out
    assert main([*common, "--resume"]) == 2  # the one epoch is done
    assert "nothing left" in capsys.readouterr().err
    assert main([*common, "--epochs-all", "2", "--resume"]) == 0  # the last flag wins: one more epoch
    assert main([*common, "--start", "imagenet"]) == 2
    assert "LATTE_RESNET50_WEIGHTS" in capsys.readouterr().err
