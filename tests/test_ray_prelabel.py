"""Pre-labelling on Ray (`latte prelabel --ray local`): the same files as the single-process run,
resuming after an interruption, and a clear, immediate error for a cluster nobody runs."""

from __future__ import annotations

import json
import time

import pytest

ray = pytest.importorskip("ray", reason="Ray is the optional 'cluster' extra (make install puts it in)")

from test_models import SMALL, _biased_maskrcnn  # noqa: E402  (a small random-weight model, as the model tests)

from latte.annotation import BoxAnnotation  # noqa: E402
from latte.cli import main  # noqa: E402
from latte.dataset import Dataset  # noqa: E402
from latte.geometry import Box3D  # noqa: E402
from latte.prelabel import propose_sequence  # noqa: E402
from latte.segmentation.maskrcnn import COCO_CATEGORIES, save_checkpoint  # noqa: E402
from latte.store import AnnotationStore  # noqa: E402
from latte.synthetic import make_sequence, write_raw_sequence  # noqa: E402


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    path = tmp_path_factory.mktemp("weights") / "maskrcnn.pth"
    save_checkpoint(path, _biased_maskrcnn(COCO_CATEGORIES, "car"), COCO_CATEGORIES, SMALL)
    return path


def _recording(root):
    drive = write_raw_sequence(make_sequence(seed=4, n_frames=4), root)
    for f in (drive / "instances").glob("*.json"):
        f.unlink()  # the generator's own masks: the model writes these
    return drive


def _documents(drive) -> dict:
    out = {}
    for path in sorted((drive / "instances").glob("*.json")):
        doc = json.loads(path.read_text())
        doc["info"].pop("date_created")  # the time it ran
        out[path.name] = doc
    return out


def test_ray_local_writes_what_one_process_writes_and_resumes(tmp_path, weights, capsys):
    alone, on_ray = _recording(tmp_path / "a"), _recording(tmp_path / "b")
    args = ["--maskrcnn-weights", str(weights), "--device", "cpu"]
    assert main(["prelabel", "--data", str(tmp_path / "a"), *args]) == 0
    # an interrupted Ray run: two frames already done (as a killed run leaves them), the rest to go
    assert main(["prelabel", "--data", str(tmp_path / "b"), "--sequence", on_ray.name, *args]) == 0
    for name in ("0000000002.json", "0000000003.json"):
        (on_ray / "instances" / name).unlink()
    before = {p.name: p.stat().st_mtime_ns for p in (on_ray / "instances").glob("*.json")}
    capsys.readouterr()
    assert main(["prelabel", "--data", str(tmp_path / "b"), "--ray", "local", "--workers", "2", *args]) == 0
    out = capsys.readouterr().out
    assert "on Ray (local): 2 worker(s)" in out and "2 frame(s) segmented" in out and "2 already done" in out
    assert {p.name: p.stat().st_mtime_ns for p in (on_ray / "instances").glob("*.json")
            if p.name in before} == before  # the frames done were not touched
    ours, theirs = _documents(on_ray), _documents(alone)
    assert sorted(ours) == sorted(theirs) and len(ours) == 4
    assert any(doc["annotations"] for doc in theirs.values())  # the model found cars
    for name, doc in ours.items():
        # The same file but for the last digits of the boxes and scores: a worker runs torch on fewer
        # threads than one process, and float sums come out in another order.
        other = theirs[name]
        assert {k: v for k, v in doc.items() if k != "annotations"} == \
            {k: v for k, v in other.items() if k != "annotations"}
        assert len(doc["annotations"]) == len(other["annotations"])
        for a, b in zip(doc["annotations"], other["annotations"], strict=True):
            assert {k: a[k] for k in a if k not in ("bbox", "score", "segmentation", "area")} == \
                {k: b[k] for k in b if k not in ("bbox", "score", "segmentation", "area")}
            assert a["bbox"] == pytest.approx(b["bbox"], abs=0.01) and a["score"] == pytest.approx(b["score"], abs=1e-4)
            assert a["area"] == pytest.approx(b["area"], rel=0.01)


def test_a_cluster_nobody_runs_fails_at_once_and_clearly(tmp_path, weights, capsys):
    _recording(tmp_path / "c")
    start = time.monotonic()
    code = main(["prelabel", "--data", str(tmp_path / "c"), "--ray", "127.0.0.1:1", "--maskrcnn-weights",
                 str(weights)])
    assert code == 2 and time.monotonic() - start < 15
    err = capsys.readouterr().err
    assert "no Ray cluster answers at 127.0.0.1:1" in err and "ray start --head" in err
    assert main(["prelabel", "--data", str(tmp_path / "c"), "--ray", "nonsense", "--maskrcnn-weights",
                 str(weights)]) == 2
    assert "give local, auto, HOST:PORT" in capsys.readouterr().err
    assert not list((tmp_path / "c").rglob("instances/*.json"))  # nothing written


def test_ray_workers_propose_what_one_process_proposes_from_the_same_masks(tmp_path, weights, capsys):
    """``--ray local --boxes``: the workers make each frame's proposals from its points and the masks
    they just made; the driver saves them as the frame's first revision, never over saved work."""
    _recording(tmp_path / "d")
    seq_id = next(iter(Dataset.discover(tmp_path / "d").sequences))
    # The recording's own settings hold on the workers too: no proposal scored under 0.66 is saved
    # (from the points alone each of its frames has some)
    root = Dataset.discover(tmp_path / "d").sequence(seq_id).root
    (root / "latte.toml").write_text("[proposals]\nmin_score = 0.66\n")
    mine = BoxAnnotation(id="mine", box=Box3D((10.0, 2.0, -0.9), (3.9, 1.6, 1.5), 0.1), label="Car", track_id=1)
    ray_store, local_store = AnnotationStore(tmp_path / "ann_ray"), AnnotationStore(tmp_path / "ann_local")
    for store in (ray_store, local_store):
        store.save(seq_id, "0000000001", 0, [mine])  # someone's work, before either run
        store.allocate_track_ids(seq_id, 1)
    capsys.readouterr()
    assert main(["prelabel", "--data", str(tmp_path / "d"), "--ray", "local", "--workers", "2", "--boxes",
                 "--annotations", str(tmp_path / "ann_ray"), "--maskrcnn-weights", str(weights),
                 "--device", "cpu"]) == 0
    out = capsys.readouterr().out
    assert "4 frame(s) segmented" in out
    # one process, proposing from the masks files the Ray run wrote
    local = propose_sequence(Dataset.discover(tmp_path / "d"), local_store, seq_id, progress=False)
    assert local.written == ["0000000000", "0000000002", "0000000003"] and local.with_masks == 3
    assert (f"{local.boxes} box(es) proposed in 3 frame(s) (3 with camera masks), 1 with saved work left alone"
            in out)
    assert local.boxes >= 3
    for ref in Dataset.discover(tmp_path / "d").sequence(seq_id).frames:
        ours, theirs = ray_store.load(seq_id, ref.frame_id), local_store.load(seq_id, ref.frame_id)
        assert ours.revision == theirs.revision == 1
        assert [(b.box, b.label, b.source, b.verified, b.attributes) for b in ours.boxes] == \
            [(b.box, b.label, b.source, b.verified, b.attributes) for b in theirs.boxes]
    assert list(ray_store.load(seq_id, "0000000001").boxes) == [mine]  # saved work untouched
    assert all(b.attributes["score"] >= 0.66 for f in ("0000000000", "0000000002", "0000000003")
               for b in ray_store.load(seq_id, f).boxes)
    # each box a new track (the ids themselves differ: each store hands them out from its own block)
    assert len({b.track_id for f in ("0000000000", "0000000002", "0000000003")
                for b in ray_store.load(seq_id, f).boxes} | {1}) == local.boxes + 1
