"""Who saved what: each revision records its annotator and time; the history lists them; an old
revision is restored as a new one (history is never rewritten); forged names are refused."""

from __future__ import annotations

import pytest
from synthetic_data import SYN_SEQ

from latte.annotation import BoxAnnotation, ValidationError
from latte.cli import main
from latte.geometry import Box3D
from latte.store import AnnotationStore, ConflictError, UnknownRevisionError

BASE = f"/api/frames/{SYN_SEQ}/0000000000"


def _box(name, x=10.0):
    return BoxAnnotation(name, Box3D((x, 0.0, -1.0), (4.0, 1.8, 1.5), 0.0), "Car")


def test_the_store_keeps_who_saved_when_and_restores_as_a_new_revision(tmp_path):
    store = AnnotationStore(tmp_path)
    store.save("s", "f", 0, [_box("a")], user="ana")
    store.save("s", "f", 1, [_box("a"), _box("b", 20)], user="ben.k@lab")
    store.save("s", "f", 2, [], user=None)
    listing = store.revision_list("s", "f")
    assert [(r["revision"], r["user"], r["boxes"]) for r in listing] == [(1, "ana", 1), (2, "ben.k@lab", 2),
                                                                          (3, None, 0)]
    assert all(r["time"].endswith("+00:00") for r in listing)
    restored = store.restore("s", "f", 3, 2, user="ana")
    assert restored.revision == 4 and [b.id for b in restored.boxes] == ["a", "b"]
    assert [r["revision"] for r in store.revision_list("s", "f")] == [1, 2, 3, 4]  # nothing rewritten
    with pytest.raises(ConflictError):
        store.restore("s", "f", 3, 1)
    with pytest.raises(UnknownRevisionError):
        store.restore("s", "f", 4, 9)
    for forged in ("", " ana", "ana\nroot", "<script>", "a" * 65, "ana/../x"):
        with pytest.raises(ValidationError):
            store.save("s", "f", 4, [], user=forged)
    assert store.load("s", "f").revision == 4


def test_history_and_restore_routes(client):
    body = {"revision": 0, "boxes": [{"id": "a", "label": "Car", "center": [10, 0, -1], "size": [4, 1.8, 1.5],
                                      "yaw": 0}]}
    assert client.put(f"{BASE}/annotation", json=body, headers={"X-Latte-User": "ana"}).status_code == 200
    assert client.put(f"{BASE}/annotation", json={"revision": 1, "boxes": []},
                      headers={"X-Latte-User": "ben"}).status_code == 200
    for forged in ("<img src=x>", "ana\tX-Evil: 1", "x" * 100, "ana;rm"):
        r = client.put(f"{BASE}/annotation", json={"revision": 2, "boxes": []}, headers={"X-Latte-User": forged})
        assert r.status_code == 400 and r.is_json
    revisions = client.get(f"{BASE}/history").get_json()["revisions"]
    assert [(r["revision"], r["user"], r["boxes"]) for r in revisions] == [(1, "ana", 1), (2, "ben", 0)]
    r = client.post(f"{BASE}/restore", json={"revision": 2, "restore": 1}, headers={"X-Latte-User": "ana"})
    assert r.status_code == 200 and r.get_json()["revision"] == 3 and [b["id"] for b in r.get_json()["boxes"]] == ["a"]
    assert client.post(f"{BASE}/restore", json={"revision": 2, "restore": 1}).status_code == 409  # stale
    assert client.post(f"{BASE}/restore", json={"revision": 3, "restore": 7}).status_code == 404
    assert client.post(f"{BASE}/restore", json={"revision": "3", "restore": 1}).status_code == 400
    assert client.get(f"/api/frames/{SYN_SEQ}/nope/history").status_code == 404
    assert client.get(f"{BASE}/history").get_json()["revisions"][-1]["user"] == "ana"


def test_latte_history_prints_the_revisions(synthetic_root, tmp_path, capsys):
    store = AnnotationStore(tmp_path / "ann")
    store.save(SYN_SEQ, "0000000001", 0, [_box("a")], user="ana")
    store.save(SYN_SEQ, "0000000001", 1, [_box("a"), _box("b", 20)], user="ben")
    assert main(["history", "--data", str(synthetic_root), "--annotations", str(tmp_path / "ann"),
                 "--sequence", SYN_SEQ]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and "revision   1" in lines[0] and "ana" in lines[0] and "1 box(es)" in lines[0]
    assert "ben" in lines[1] and "2 box(es)" in lines[1]
    assert main(["history", "--data", str(synthetic_root), "--annotations", str(tmp_path / "ann"),
                 "--sequence", SYN_SEQ, "--frame", "0000000000"]) == 0
    assert "nothing saved in 0000000000" in capsys.readouterr().out
