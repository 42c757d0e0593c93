"""The sequence overview: each track's state frame by frame, the unverified boxes, and reading
only the frames saved since the last look."""

from latte.annotation import BoxAnnotation
from latte.dataset import Dataset
from latte.geometry import Box3D
from latte.review import ReviewIndex
from latte.store import AnnotationStore
from latte.synthetic import make_sequence, write_raw_sequence


def _box(name, track, x, verified=False, **attributes):
    return BoxAnnotation(name, Box3D((x, 0.0, -1.0), (4.0, 1.8, 1.5), 0.0), "Car", track_id=track,
                         source="manual" if verified else "tracked", verified=verified, attributes=attributes)


def test_overview_cells_counts_and_unverified(tmp_path):
    write_raw_sequence(make_sequence(seed=1, n_frames=5), tmp_path / "data", date="2000_01_01", drive=9)
    seq = next(iter(Dataset.discover(tmp_path / "data").sequences.values()))
    f = seq.frame_ids
    store = AnnotationStore(tmp_path / "ann")
    store.save(seq.id, f[0], 0, [_box("a0", 1, 10, verified=True), _box("loose", None, 5)])
    store.save(seq.id, f[1], 0, [_box("a1", 1, 11), _box("b1", 2, 20, predicted=True)])
    # frame 2: track 1 has no box (missing between its first and last); track 2 ended in frame 1
    store.save(seq.id, f[3], 0, [_box("a3", 1, 13, verified=True)])
    index = ReviewIndex(store)
    view = index.overview(seq)
    assert view["frames"] == f
    rows = {r["track_id"]: r for r in view["tracks"]}
    assert rows[1]["cells"] == "vm-v." and rows[1]["label"] == "Car"
    assert rows[2]["cells"] == ".p..."
    assert [r["track_id"] for r in view["tracks"]] == [1, 2]  # by first frame
    assert view["untracked"] == [{"frame": f[0], "box_id": "loose", "state": "machine-made"}]
    assert view["unverified"] == {f[0]: ["loose"], f[1]: ["a1", "b1"]}
    assert view["counts"] == {"verified": 2, "machine-made": 2, "predicted": 1, "missing": 1}
    # Accepting a box changes its cell; the other frames are not read again.
    saved = store.load(seq.id, f[1])
    store.save(seq.id, f[1], saved.revision, [_box("a1", 1, 11, verified=True), saved.boxes[1]])
    reads = []
    real = store.load
    store.load = lambda s, fr: reads.append(fr) or real(s, fr)
    again = index.overview(seq)
    assert reads == [f[1]]
    assert {r["track_id"]: r["cells"] for r in again["tracks"]}[1] == "vv-v."
    assert again["unverified"] == {f[0]: ["loose"], f[1]: ["b1"]}


def test_an_unannotated_recording_has_nothing_to_review(tmp_path):
    write_raw_sequence(make_sequence(seed=1, n_frames=2), tmp_path / "data", date="2000_01_01", drive=9)
    seq = next(iter(Dataset.discover(tmp_path / "data").sequences.values()))
    view = ReviewIndex(AnnotationStore(tmp_path / "ann")).overview(seq)
    assert view["tracks"] == [] and view["unverified"] == {} and view["untracked"] == []
    assert set(view["counts"].values()) == {0}


def test_one_object_boxed_twice_in_a_frame_is_flagged(tmp_path):
    """Tracking into frames that held one-click boxes of the same cars left both sets; the review grid
    did not say so."""
    write_raw_sequence(make_sequence(seed=1, n_frames=3), tmp_path / "data", date="2000_01_01", drive=9)
    seq = next(iter(Dataset.discover(tmp_path / "data").sequences.values()))
    f = seq.frame_ids
    store = AnnotationStore(tmp_path / "ann")
    store.save(seq.id, f[0], 0, [_box("a", 1, 10), _box("b", 2, 20)])
    store.save(seq.id, f[1], 0, [_box("a", 1, 10), _box("twin", 7, 10.4), _box("far", 3, 14.5)])
    view = ReviewIndex(store).overview(seq)
    assert view["twins"] == {f[1]: [["a", "twin"]]}  # 0.4 m apart: one car; 4.5 m: two
