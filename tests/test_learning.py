"""The tool learns the project's object sizes from the boxes the annotator checked."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_data import SYN_SEQ

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.learning import MIN_OBJECTS, PriorLearner, learn_priors, measurements
from latte.oneclick import SIZE_PRIORS, one_click
from latte.settings import Settings
from latte.store import AnnotationStore

LONG_CAR = (4.7, 1.9, 1.5)  # the raw drive's sedans, longer than KITTI's 3.9 m


def _car(i: int, size=LONG_CAR, track=None, verified=True, source="oneclick") -> BoxAnnotation:
    return BoxAnnotation(f"c{i}", Box3D((8.0 + 6 * i, 3.0, -0.9), size, 0.0), "Car", track_id=track,
                         source=source, verified=verified)


def test_a_class_is_learned_from_its_checked_objects_each_counted_once():
    found = measurements("s", [_car(i, (4.6 + 0.1 * i, 1.9, 1.5)) for i in range(MIN_OBJECTS - 1)])
    assert learn_priors(found) == {}  # too few objects yet
    # A parked car verified in 40 frames is one object: it does not outvote the others.
    parked = [m for f in range(40) for m in measurements("s", [_car(99, (3.0, 1.5, 1.4), track=7)])]
    found += measurements("s", [_car(50, (5.0, 1.9, 1.5))])
    prior = learn_priors(found + parked)["Car"]
    assert prior.objects == MIN_OBJECTS + 1 and prior.boxes == MIN_OBJECTS + 40
    assert prior.size == pytest.approx((4.75, 1.9, 1.5), abs=0.011)  # 40 votes for 3.0 m would make it 3.0
    assert prior.spread[1] == pytest.approx(0.0)
    # Unchecked boxes (tracked, proposed, one-clicked and never verified) teach nothing.
    unchecked = measurements("s", [_car(i, (9.0, 3.0, 3.0), verified=False) for i in range(10)])
    assert learn_priors(unchecked) == {}
    # Drawn by hand is checked, verified or not.
    drawn = measurements("s", [_car(i, verified=False, source="manual") for i in range(MIN_OBJECTS)])
    assert learn_priors(drawn)["Car"].size == LONG_CAR


def test_the_learner_reads_only_what_was_saved_since_and_keeps_the_reset(tmp_path, monkeypatch):
    store = AnnotationStore(tmp_path)
    learner = PriorLearner(store, lambda: ["s"])
    assert learner.refresh() == 0 and learner.priors(SIZE_PRIORS) == SIZE_PRIORS  # a fresh project: the defaults
    for f in range(MIN_OBJECTS):
        store.save("s", f"{f:03d}", 0, [_car(f)])
    version = learner.refresh()
    assert version > 0 and learner.priors(SIZE_PRIORS)["Car"] == LONG_CAR
    assert learner.priors(SIZE_PRIORS)["Van"] == SIZE_PRIORS["Van"]
    reads = []
    monkeypatch.setattr(store, "load", lambda s, f, load=store.load: reads.append(f) or load(s, f))
    assert learner.refresh() == version and reads == []  # nothing saved since: nothing read
    store.save("s", "002", 1, [_car(2), _car(9, verified=False)])
    learner.refresh()
    assert reads == ["002"]
    learner.set_reset("Car", True)
    assert learner.priors(SIZE_PRIORS)["Car"] == SIZE_PRIORS["Car"]
    table = learner.table(SIZE_PRIORS)["Car"]
    assert table["source"] == "default" and table["learned"]["size"] == list(LONG_CAR) and table["reset"]
    again = PriorLearner(store, lambda: ["s"])  # a restart: learned again from the store, the reset kept
    assert again.reset == {"Car"} and again.priors(SIZE_PRIORS)["Car"] == SIZE_PRIORS["Car"]
    again.refresh()
    assert again.learned["Car"].size == LONG_CAR
    assert json.loads((tmp_path / "learned" / "priors.json").read_text()) == {"reset": ["Car"]}
    again.set_reset("Car", False)
    assert again.priors(SIZE_PRIORS)["Car"] == LONG_CAR


def test_a_damaged_priors_file_sets_no_class_back(tmp_path):
    store = AnnotationStore(tmp_path)
    (tmp_path / "learned").mkdir()
    (tmp_path / "learned" / "priors.json").write_text("{not json")
    for f in range(MIN_OBJECTS):
        store.save("s", f"{f:03d}", 0, [_car(f)])
    learner = PriorLearner(store, lambda: ["s"])
    assert learner.reset == set()
    learner.refresh()
    assert learner.priors(SIZE_PRIORS)["Car"] == LONG_CAR
    assert (tmp_path / "learned" / "priors.json").read_text() == "{not json"  # learning writes nothing


def test_settings_and_the_index_fit_with_the_priors_given(synthetic_scene_index):
    index, car = synthetic_scene_index
    settings = Settings().with_priors({**SIZE_PRIORS, "Car": (6.0, 2.2, 1.6)})
    assert settings.tracking.oneclick.size_priors["Car"] == (6.0, 2.2, 1.6)  # tracking's re-fit too
    plain = Settings()
    assert plain.with_priors(dict(SIZE_PRIORS)) is plain  # nothing learned: the same settings object
    before = one_click(index, car, label="Car").box
    index.use_priors(settings.oneclick.size_priors)
    after = one_click(index, car, label="Car").box
    assert max(after.size[:2]) > max(before.size[:2]) + 0.5  # a partly seen car completed to the prior given
    index.use_priors(SIZE_PRIORS)
    assert one_click(index, car, label="Car").box == before


@pytest.fixture()
def synthetic_scene_index():
    """A synthetic scene's index and a point of the car it sees least of (completed from the prior)."""
    from latte.frame import prepare_frame
    from latte.synthetic import make_scene

    scene = make_scene(1)
    index = prepare_frame(scene.points).index
    cars = [o for o in scene.objects if o.is_object and o.label == "Car"]
    counts = [int(np.count_nonzero((scene.point_ids == o.id) & ~index.ground)) for o in cars]
    seen = [(n, o) for n, o in zip(counts, cars, strict=True) if n >= 40]
    _, car = min(seen, key=lambda t: t[0])
    mine = np.flatnonzero((scene.point_ids == car.id) & ~index.ground)
    return index, scene.points[mine[len(mine) // 2], :3].astype(np.float64)


FRAMES = ("0000000000", "0000000001", "0000000002")


def test_the_app_learns_from_saves_and_the_page_can_reset_a_class(client):
    classes = client.get("/api/classes").get_json()
    assert classes["priors"]["Car"]["source"] == "default" and classes["size_priors"]["Car"] == list(SIZE_PRIORS["Car"])
    # Five verified long cars over the recording's frames: the project's cars are 4.7 m long.
    for k, frame in enumerate(FRAMES):
        boxes = [_car(2 * k + j).to_json() for j in range(2)]
        assert client.put(f"/api/frames/{SYN_SEQ}/{frame}/annotation", json={"revision": 0, "boxes": boxes}
                          ).status_code == 200
    classes = client.get("/api/classes").get_json()
    car = classes["priors"]["Car"]
    assert car["source"] == "learned" and car["learned"]["objects"] == 6 and car["size"] == list(LONG_CAR)
    assert classes["size_priors"]["Car"] == list(LONG_CAR)
    placed = client.post(f"/api/frames/{SYN_SEQ}/{FRAMES[0]}/place", json={"center": [20.0, -6.0], "label": "Car"})
    assert placed.get_json()["box"]["size"] == list(LONG_CAR)  # the draw tool's box is the project's car
    r = client.post("/api/classes/Car/prior", json={"reset": True})
    assert r.status_code == 200 and r.get_json()["source"] == "default"
    assert r.get_json()["size"] == list(SIZE_PRIORS["Car"])
    placed = client.post(f"/api/frames/{SYN_SEQ}/{FRAMES[0]}/place", json={"center": [20.0, -6.0], "label": "Car"})
    assert placed.get_json()["box"]["size"] == list(SIZE_PRIORS["Car"])
    assert client.post("/api/classes/Car/prior", json={"reset": "yes"}).status_code == 400
    assert client.post("/api/classes/Boat/prior", json={"reset": True}).status_code == 404
    assert client.post("/api/classes/Car/prior", json={"reset": False}).get_json()["source"] == "learned"


def test_latte_learn_prints_what_was_learned_and_from_what(tmp_path, capsys):
    from latte.cli import main

    store = AnnotationStore(tmp_path)
    for f in range(MIN_OBJECTS):
        store.save("drive", f"{f:03d}", 0, [_car(f, track=f), _car(10 + f, (9.0, 3.0, 3.0), verified=False)])
    store.save("drive", "005", 0, [BoxAnnotation("p", Box3D((5.0, 2.0, -1.0), (0.6, 0.6, 1.7), 0.0), "Pedestrian",
                                                 verified=True)])
    assert main(["learn", "--annotations", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "1 sequence(s) with saved frames" in out
    car = next(line for line in out.splitlines() if line.strip().startswith("Car "))
    assert "4.70 x 1.90 x 1.50" in car and "learned from 5 objects (5 boxes)" in car
    pedestrian = next(line for line in out.splitlines() if line.strip().startswith("Pedestrian "))
    assert "default (1 of 5 objects)" in pedestrian and "0.80 x 0.60 x 1.73" in pedestrian
    assert "proposals: 0 kept and 0 deleted" in out and "the rules' scores stand" in out
    assert main(["learn", "--annotations", str(tmp_path / "nowhere")]) == 2
    assert "no annotations folder" in capsys.readouterr().err
