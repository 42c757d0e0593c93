import json

import pytest

from latte.annotation import BoxAnnotation, ValidationError, parse_boxes
from latte.geometry import Box3D
from latte.store import AnnotationStore, ConflictError, CorruptAnnotationError, StoreError


def _box(box_id="a1", x=5.0, **kw):
    return BoxAnnotation(id=box_id, box=Box3D((x, 1.0, -0.8), (4.0, 1.7, 1.5), 0.2), label="Car", **kw)


def test_new_frame_is_revision_zero(tmp_path):
    ann = AnnotationStore(tmp_path).load("seq", "000001")
    assert ann.revision == 0 and ann.boxes == ()


def test_save_and_load_round_trip(tmp_path):
    store = AnnotationStore(tmp_path)
    saved = store.save("seq", "000001", 0, [_box(track_id=3, source="oneclick", attributes={"note": "x"})])
    assert saved.revision == 1
    again = AnnotationStore(tmp_path).load("seq", "000001")  # a fresh store reads the file
    assert again == saved
    assert json.loads((tmp_path / "seq" / "000001.json").read_text())["boxes"][0]["track_id"] == 3


def test_stale_revision_conflicts_and_writes_nothing(tmp_path):
    store = AnnotationStore(tmp_path)
    store.save("seq", "f", 0, [_box()])
    before = (tmp_path / "seq" / "f.json").read_bytes()
    with pytest.raises(ConflictError) as exc:
        store.save("seq", "f", 0, [_box(x=9.0)])
    assert exc.value.current == 1
    assert (tmp_path / "seq" / "f.json").read_bytes() == before
    assert len(store.history("seq", "f")) == 1


def test_every_revision_is_in_the_history(tmp_path):
    store = AnnotationStore(tmp_path)
    for rev in range(3):
        store.save("seq", "f", rev, [_box(x=float(rev))])
    history = store.history("seq", "f")
    assert [h["revision"] for h in history] == [1, 2, 3]
    assert [h["boxes"][0]["center"][0] for h in history] == [0.0, 1.0, 2.0]
    assert store.revisions("seq") == {"f": 3}
    assert not list((tmp_path / "seq").glob(".*tmp"))  # no temporary files left behind


def test_corrupt_file_is_reported_and_never_overwritten(tmp_path):
    store = AnnotationStore(tmp_path)
    path = tmp_path / "seq" / "f.json"
    path.parent.mkdir(parents=True)
    path.write_text('{"revision": 2, "boxes": [')
    with pytest.raises(CorruptAnnotationError, match="corrupt"):
        store.load("seq", "f")
    with pytest.raises(CorruptAnnotationError):
        store.save("seq", "f", 2, [])
    assert path.read_text() == '{"revision": 2, "boxes": ['


def test_file_of_another_frame_is_corrupt(tmp_path):
    store = AnnotationStore(tmp_path)
    store.save("seq", "a", 0, [])
    (tmp_path / "seq" / "b.json").write_bytes((tmp_path / "seq" / "a.json").read_bytes())
    with pytest.raises(CorruptAnnotationError, match="names seq/a"):
        store.load("seq", "b")


@pytest.mark.parametrize("bad", ["..", "a/b", "", "x\\y"])
def test_unsafe_ids_are_refused(tmp_path, bad):
    with pytest.raises(StoreError, match="not a safe name"):
        AnnotationStore(tmp_path).load(bad, "f")


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("center", [1, 2], "center must be a list of 3"),
        ("center", [1, 2, float("nan")], "finite"),
        ("size", [1, -2, 1], "size must be over 0.01 m"),
        ("size", [1e-320, 1, 1], "size must be over 0.01 m"),
        ("size", [700, 700, 2], "at most 30 m"),
        ("center", [1e308, 0, 0], "within 500 m of the sensor"),
        ("center", [0, -500.5, 0], "within 500 m of the sensor"),
        ("yaw", 1e300, "angle in radians"),
        ("track_id", 10**20, "2\\^53 - 1"),
        ("track_id", 2**53, "2\\^53 - 1"),
        ("yaw", "0", "yaw must be a finite number"),
        ("label", "Bus", "is not one of"),
        ("source", "robot", "source"),
        ("verified", "yes", "verified"),
        ("track_id", -1, "track_id"),
        ("id", "../x", "box id"),
        ("colour", "red", "unknown box field"),
    ],
)
def test_box_validation_names_the_field(field, value, message):
    data = _box().to_json() | {field: value}
    with pytest.raises(ValidationError, match=message):
        BoxAnnotation.from_json(data)


def test_duplicate_box_ids_are_refused():
    with pytest.raises(ValidationError, match="unique"):
        parse_boxes([_box().to_json(), _box().to_json()])


def test_saved_revisions_come_from_the_log_not_the_frames(tmp_path):
    store = AnnotationStore(tmp_path)
    for frame in ("a", "b", "c"):
        store.save("s", frame, 0, [])
    store.save("s", "b", 1, [])
    assert store.revisions("s") == {"a": 1, "b": 2, "c": 1}
    (tmp_path / "s" / "a.json").unlink()  # the log is what is read: no frame file is opened
    again = AnnotationStore(tmp_path)  # a restart reads the log
    assert again.revisions("s") == {"a": 1, "b": 2, "c": 1}
    with open(tmp_path / "s" / "revisions.log", "ab") as log:
        log.write(b"c 7")  # a save torn mid-line: skipped
    assert AnnotationStore(tmp_path).revisions("s")["c"] == 1
    after = AnnotationStore(tmp_path)
    after.save("s", "b", 2, [])
    assert AnnotationStore(tmp_path).revisions("s") == {"a": 1, "b": 3, "c": 1}  # nothing glued to the tear
    assert AnnotationStore(tmp_path).revisions("missing") == {}


def test_a_store_without_a_log_builds_it_from_the_frames_once(tmp_path):
    store = AnnotationStore(tmp_path)
    store.save("s", "a", 0, [])
    store.save("s", "a", 1, [])
    (tmp_path / "s" / "revisions.log").unlink()  # as saved by an older version
    fresh = AnnotationStore(tmp_path)
    assert fresh.revisions("s") == {"a": 2}
    assert (tmp_path / "s" / "revisions.log").read_text() == "a 2\n"
    fresh.save("s", "b", 0, [])
    assert AnnotationStore(tmp_path).revisions("s") == {"a": 2, "b": 1}


def test_the_revision_log_is_compacted_when_mostly_stale(tmp_path):
    store = AnnotationStore(tmp_path)
    for revision in range(1100):
        store.save("s", "a", revision, [])
    lines = (tmp_path / "s" / "revisions.log").read_text().splitlines()
    assert len(lines) < 1100 and lines[-1] == "a 1100"
    assert AnnotationStore(tmp_path).revisions("s") == {"a": 1100}


def test_track_ids_are_never_handed_out_twice(tmp_path):
    from latte.annotation import BoxAnnotation
    from latte.geometry import Box3D

    store = AnnotationStore(tmp_path)
    box = BoxAnnotation("x", Box3D((5, 0, -1), (4, 2, 1.5), 0), "Car", track_id=41)
    store.save("s", "a", 0, [box])  # saved by an older version: no counter yet
    assert store.allocate_track_ids("s", 2) == [42, 43]
    assert store.allocate_track_ids("s", 3) == [44, 45, 46]  # from the block in memory
    assert store.allocate_track_ids("s", 0) == []
    restarted = AnnotationStore(tmp_path)  # the first store is gone: a restart
    [after_restart] = restarted.allocate_track_ids("s")
    assert after_restart > 46  # never an id handed out before (the rest of a block is skipped)
    many = restarted.allocate_track_ids("s", 200)  # more than a block at once
    assert many == list(range(after_restart + 1, after_restart + 201))
    assert AnnotationStore(tmp_path).allocate_track_ids("s")[0] > many[-1]
