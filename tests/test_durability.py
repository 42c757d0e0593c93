"""Nothing acknowledged is lost: kill -9 at every step of a save, torn history lines, racing long jobs."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import jobs
import pytest

from latte.annotation import BoxAnnotation
from latte.geometry import Box3D
from latte.store import AnnotationStore, merge_boxes

STEPS = ("validated", "frame_written", "history_appended", "logged")

CRASH = textwrap.dedent("""
    import os, signal, sys
    from latte.annotation import BoxAnnotation
    from latte.geometry import Box3D
    from latte.store import AnnotationStore

    root, step, revision = sys.argv[1], sys.argv[2], int(sys.argv[3])
    store = AnnotationStore(root)
    store.fault = lambda name: os.kill(os.getpid(), signal.SIGKILL) if name == step else None
    box = BoxAnnotation(f"b{revision}", Box3D((10.0 + revision, 0.0, -1.0), (4.0, 1.7, 1.5), 0.0), "Car")
    store.save("s", "f", revision, [box], user="crashing")
    print("acknowledged")
""")


def _box(k: int) -> BoxAnnotation:
    return BoxAnnotation(f"b{k}", Box3D((10.0 + k, 0.0, -1.0), (4.0, 1.7, 1.5), 0.0), "Car")


def _crash_at(root, step: str, revision: int) -> bool:
    """Save revision ``revision + 1`` in another process killed (SIGKILL) at ``step``; True if it answered."""
    done = subprocess.run([sys.executable, "-c", CRASH, str(root), step, str(revision)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode in (0, -9), done.stderr
    return "acknowledged" in done.stdout


def _consistent(store: AnnotationStore) -> list[int]:
    """History and frame agree: each revision once, in order, the last the frame's own."""
    current = store.load("s", "f")
    revisions = [r["revision"] for r in store.history("s", "f")]
    assert revisions == sorted(set(revisions)) and revisions[-1] == current.revision, (revisions, current.revision)
    assert [r["revision"] for r in store.revision_list("s", "f")] == revisions
    assert store.revisions("s")["f"] in (current.revision, current.revision - 1)  # the log never runs ahead
    return revisions


@pytest.mark.parametrize("step", STEPS)
def test_kill_9_at_every_step_of_a_save_loses_nothing_acknowledged(tmp_path, step):
    store = AnnotationStore(tmp_path)
    store.save("s", "f", 0, [_box(0)], user="first")  # revision 1, acknowledged
    answered = _crash_at(tmp_path, step, 1)
    assert not answered  # killed before it could answer
    again = AnnotationStore(tmp_path)  # a restarted server
    current = again.load("s", "f")
    assert current.revision == (1 if step == "validated" else 2)
    revisions = _consistent(again)
    # The next save is the revision after the frame's, never one the history already holds.
    saved = again.save("s", "f", current.revision, [_box(7)], user="next")
    after = _consistent(again)
    assert after == [*revisions, saved.revision]
    for record in again.history("s", "f"):  # every listed revision restores to what the frame held
        assert record["boxes"] and record["frame"] == "f"
    first = again.history("s", "f")[0]
    assert first["user"] == "first" and [b["id"] for b in first["boxes"]] == ["b0"]
    if step != "validated":  # the crashed save reached the frame file: its line, who and when, is in history
        crashed = again.history("s", "f")[1]
        assert crashed["user"] == "crashing" and crashed["revision"] == 2 and crashed["saved_at"] > 0
        assert sum(1 for line in again._history_path("s", "f").read_bytes().splitlines()
                   if json.loads(line)["revision"] == 2) == 1


def test_an_older_versions_phantom_revision_is_not_offered(tmp_path):
    """Older versions appended history first: a kill between the two writes left revision N in the history
    while the frame stayed at N - 1, and the next save wrote N again."""
    store = AnnotationStore(tmp_path)
    store.save("s", "f", 0, [_box(0)])
    phantom = dict(store.history("s", "f")[0], revision=2, boxes=[_box(9).to_json()], user="never answered")
    with open(store._history_path("s", "f"), "ab") as log:
        log.write(json.dumps(phantom).encode() + b"\n")
    fresh = AnnotationStore(tmp_path)
    assert [r["revision"] for r in fresh.history("s", "f")] == [1]  # N is not offered for restore
    with pytest.raises(KeyError):
        fresh.restore("s", "f", 1, 2)
    fresh.save("s", "f", 1, [_box(1)], user="real")
    [first, second] = fresh.history("s", "f")
    assert second["user"] == "real" and [b["id"] for b in second["boxes"]] == ["b1"]


def test_a_torn_history_line_is_skipped_and_the_rest_serves(tmp_path):
    store = AnnotationStore(tmp_path)
    for k in range(3):
        store.save("s", "f", k, [_box(k)])
    path = store._history_path("s", "f")
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(lines[0] + lines[1][: len(lines[1]) // 2] + b"\n" + lines[2] + b'{"revision": 4, "bo')
    fresh = AnnotationStore(tmp_path)
    assert [r["revision"] for r in fresh.history("s", "f")] == [1, 3]
    fresh.save("s", "f", 3, [_box(4)])  # the torn tail is cut before the next line
    assert [r["revision"] for r in fresh.history("s", "f")] == [1, 3, 4]
    assert path.read_bytes().endswith(b"\n") and b'{"revision": 4, "bo' not in path.read_bytes()
    assert fresh.restore("s", "f", 4, 1).revision == 5


def test_update_writes_nothing_when_nothing_changes(tmp_path):
    store = AnnotationStore(tmp_path)
    store.save("s", "f", 0, [_box(0)])
    assert store.update("s", "f", lambda current: list(current.boxes)) is None
    assert store.update("s", "f", lambda current: None) is None
    assert store.load("s", "f").revision == 1 and len(store.history("s", "f")) == 1
    saved = store.update("s", "f", lambda current: [*current.boxes, _box(1)], user="job")
    assert saved.revision == 2 and store.history("s", "f")[-1]["user"] == "job"


def test_three_way_merge_keeps_what_each_side_did():
    base = [_box(0), _box(1), _box(2), _box(3)]
    moved = BoxAnnotation("b1", Box3D((0.0, 5.0, -1.0), (4.0, 1.7, 1.5), 0.0), "Car")
    tracked = BoxAnnotation("b2", Box3D((30.0, 5.0, -1.0), (4.0, 1.7, 1.5), 0.0), "Car", source="tracked")
    ours = [base[0], base[1], tracked, _box(8)]  # re-fitted b2, deleted b3, added b8
    theirs = [base[0], moved, base[3], _box(9)]  # moved b1, deleted b2, added b9
    merged = {b.id: b for b in merge_boxes(base, ours, theirs)}
    assert set(merged) == {"b0", "b1", "b8", "b9"}  # b2 they deleted, b3 we did
    assert merged["b1"] == moved


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """An 8-frame synthetic drive with its truth."""
    from latte.synthetic import make_sequence, write_raw_sequence

    root = tmp_path_factory.mktemp("race")
    folder = write_raw_sequence(make_sequence(seed=4, n_frames=8), root, date="2000_01_01", drive=7)
    return root, folder.name


def _http(root, tmp_path):
    from http_client import HttpClient

    from app import create_app

    return HttpClient(create_app({"DATA_DIR": str(root), "ANNOTATIONS_DIR": str(tmp_path / "ann"), "TESTING": True}))


@pytest.fixture()
def served(drive, tmp_path):
    """The drive served over real HTTP (annotations under tmp_path/ann): (client, sequence id)."""
    root, seq = drive
    client = _http(root, tmp_path)
    yield client, seq
    client.close()


def _frames(seq_count=8):
    return [f"{i:010d}" for i in range(seq_count)]


def test_every_acknowledged_save_survives_track_through_and_interpolation(drive, tmp_path):
    """One client keeps adding a box to frames 1-7 (read, then PUT with that revision) while track_through
    runs twice and an interpolation saves: each save answered 200 is still there at the end (33 of 402
    were overwritten by track_through's revision)."""
    import threading

    root, seq = drive
    client = _http(root, tmp_path)
    try:
        truth = json.loads((root / "2000_01_01" / seq / "truth" / "0000000000.json").read_text())["objects"]
        cars = [o for o in truth if o["label"] == "Car"]
        boxes = [{"id": f"o{k}", "label": "Car", "center": o["center"], "size": o["size"], "yaw": o["yaw"],
                  "track_id": k, "verified": True} for k, o in enumerate(cars)]
        first = f"/api/frames/{seq}/0000000000/annotation"
        assert client.put(first, json={"revision": 0, "boxes": boxes}).status_code == 200
        last = json.loads((root / "2000_01_01" / seq / "truth" / "0000000007.json").read_text())["objects"]
        end = next(o for o in last if o["track_id"] == cars[0]["track_id"])
        key = {"id": "end0", "label": "Car", "center": end["center"], "size": end["size"], "yaw": end["yaw"],
               "track_id": 0, "verified": True}
        assert client.put(f"/api/frames/{seq}/0000000007/annotation",
                          json={"revision": 0, "boxes": [key]}).status_code == 200
        acknowledged: dict[str, set[str]] = {f: set() for f in _frames()[1:7]}
        stop = threading.Event()

        def keep_saving():
            k = 0
            while not stop.is_set():
                frame = _frames()[1 + k % 6]
                url = f"/api/frames/{seq}/{frame}/annotation"
                current = client.get(url).get_json()
                box = {"id": f"u{k}", "label": "Car", "center": [-150.0 + k % 50, 150.0, 0.0],
                       "size": [4.0, 1.7, 1.5], "yaw": 0.0}
                reply = client.put(url, json={"revision": current["revision"], "boxes": [*current["boxes"], box]},
                                   headers={"X-Latte-User": "saver"})
                if reply.status_code == 200:
                    acknowledged[frame].add(box["id"])
                else:
                    assert reply.status_code == 409, reply.get_json()
                k += 1

        saver = threading.Thread(target=keep_saving)
        saver.start()
        try:
            for _ in range(2):
                reply = client.post(f"/api/frames/{seq}/0000000000/track_through", json={"frames": 7},
                                    headers={"X-Latte-User": "tracker"})
                jobs.result(client, reply)
            for _ in range(200):  # the poses are computed in the background first
                reply = client.post(f"/api/sequences/{seq}/interpolate", json={"track_id": 0, "save": True})
                if reply.status_code != 503:
                    break
                stop.wait(0.2)
            assert reply.status_code == 200, reply.get_json()
        finally:
            stop.set()
            saver.join(timeout=120)
        assert sum(len(ids) for ids in acknowledged.values()) >= 10
        for frame, ids in acknowledged.items():
            saved = client.get(f"/api/frames/{seq}/{frame}/annotation").get_json()
            assert ids <= {b["id"] for b in saved["boxes"]}, frame
            users = {r["user"] for r in client.get(f"/api/frames/{seq}/{frame}/history").get_json()["revisions"]}
            assert users <= {"saver", "tracker", None} and "tracker" in users
    finally:
        client.close()


def test_track_through_with_nothing_to_carry_writes_nothing(served):
    client, seq = served
    base = f"/api/frames/{seq}/0000000000"
    reply = client.post(f"{base}/track_through", json={"frames": 3})
    assert reply.status_code == 422 and reply.get_json()["error"] == "nothing_to_track"
    box = {"id": "a", "label": "Car", "center": [12.0, 1.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.0,
           "track_id": 3}
    assert client.put(f"{base}/annotation", json={"revision": 0, "boxes": [box]}).status_code == 200
    for ids, status in (([-1, 10**30], 400), ([7], 422), ([2**53], 400)):
        reply = client.post(f"{base}/track_through", json={"frames": 3, "track_ids": ids})
        assert reply.status_code == status, (ids, reply.get_json())
    revisions = client.get("/api/sequences").get_json()["sequences"][0]["revisions"]
    assert revisions == {"0000000000": 1}  # no empty revision anywhere


def test_a_torn_history_line_still_serves_the_history_and_restore(served, tmp_path):
    client, seq = served
    base = f"/api/frames/{seq}/0000000002"
    box = {"id": "a", "label": "Car", "center": [12.0, 1.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.0}
    for revision in range(3):
        assert client.put(f"{base}/annotation", json={"revision": revision, "boxes": [box]}).status_code == 200
    history = tmp_path / "ann" / seq / "history" / "0000000002.jsonl"
    lines = history.read_bytes().splitlines(keepends=True)
    history.write_bytes(lines[0] + b'{"revision": 2, "boxes": [{"id"\n' + lines[2])
    listed = client.get(f"{base}/history").get_json()["revisions"]
    assert [r["revision"] for r in listed] == [1, 3]
    reply = client.post(f"{base}/restore", json={"revision": 3, "restore": 1})
    assert reply.status_code == 200 and reply.get_json()["revision"] == 4
    assert client.post(f"{base}/restore", json={"revision": 4, "restore": 2}).status_code == 404


def test_jobs_report_progress_cancel_between_steps_and_keep_one_a_client():
    import threading

    from app.jobs import JobLimit, Jobs

    runner = Jobs(per_client=1, total=2)
    go, stepped = threading.Event(), []

    def work(progress, cancelled):
        for k in range(100):
            if cancelled():
                break
            go.wait(10)
            progress(k + 1, 100)
            stepped.append(k)
            go.clear()
        return {"steps": len(stepped)}

    job = runner.submit("t", "ann", "counting", 100, work)
    with pytest.raises(JobLimit, match="a job of yours is still running"):
        runner.submit("t", "ann", "again", 1, work)
    release = threading.Event()
    other = runner.submit("t", "bob", "quick", 1, lambda progress, cancelled: release.wait(10) and 7)
    with pytest.raises(JobLimit, match="runs 2 jobs already"):
        runner.submit("t", "carol", "third", 1, work)
    release.set()
    go.set()
    while job.done < 1:
        threading.Event().wait(0.01)
    job.cancel.set()
    go.set()
    while job.state == "running":
        threading.Event().wait(0.01)
    assert job.state == "cancelled" and job.to_json()["result"]["steps"] < 100 and job.to_json()["done"] >= 1
    while other.state == "running":
        threading.Event().wait(0.01)
    assert other.to_json()["result"] == 7
    assert runner.submit("t", "ann", "after", 1, lambda p, c: None).state in ("running", "done")


def test_a_failed_job_says_why_without_internals(drive, tmp_path):
    from app.errors import describe
    from app.jobs import Jobs
    from latte.store import ConflictError

    runner = Jobs(describe_error=describe)

    def boom(progress, cancelled):
        raise ConflictError("s", "f", 1, 2)

    job = runner.submit("t", "ann", "boom", 1, boom)
    while job.state == "running":
        threading_wait()
    assert job.to_json()["error"] == "conflict" and "revision 2" in job.to_json()["detail"]
    job = runner.submit("t", "ann", "bug", 1, lambda p, c: 1 / 0)
    while job.state == "running":
        threading_wait()
    assert job.to_json()["error"] == "internal_error" and "division" not in job.to_json()["detail"]


def threading_wait():
    import threading

    threading.Event().wait(0.01)


def test_propagating_more_boxes_than_a_request_may_is_refused_at_once(served):
    client, seq = served
    base = f"/api/frames/{seq}/0000000000"
    many = [{"id": f"m{k}", "label": "Pedestrian", "center": [-40.0 + (k % 40) * 2.0, -40.0 + (k // 40) * 2.0, 0.0],
             "size": [0.6, 0.6, 1.7], "yaw": 0.0, "track_id": k} for k in range(501)]
    assert client.put(f"{base}/annotation", json={"revision": 0, "boxes": many}).status_code == 200
    reply = client.post(f"{base}/propagate", json={"to_frame": "0000000001"})
    assert reply.status_code == 422 and reply.get_json()["error"] == "too_many_boxes"
    assert "501 boxes" in reply.get_json()["detail"]
