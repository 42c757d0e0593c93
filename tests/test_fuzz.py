"""Every JSON route against generated bodies (hypothesis): types, nesting, extreme finite numbers,
unicode and sizes never get a 500, and nothing on disk changes unless the answer is 200."""

from __future__ import annotations

import hashlib

import jobs
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from synthetic_data import SYN_SEQ

FRAME = f"/api/frames/{SYN_SEQ}/0000000001"
KEYS = ["revision", "boxes", "dontcare", "restore", "point", "label", "boxes", "center", "size", "yaw", "to_frame",
        "frames", "backward", "track_ids", "track_id", "save", "box", "source", "propose_new", "id", "verified",
        "into", "skip", "skip_track_ids", "at_frame"]

extreme = st.one_of(st.integers(min_value=-(10**30), max_value=10**30),
                    st.floats(allow_nan=False, allow_infinity=False),
                    st.sampled_from([0, 1, -1, 1e308, -1e308, 5e-324, 2**53, 2**63, 0.5, 700.0, 1e6]))
near = st.one_of(st.floats(min_value=-60, max_value=60), st.integers(min_value=-3, max_value=40), extreme)
scalars = st.one_of(st.none(), st.booleans(), extreme, st.text(max_size=20),
                    st.sampled_from(["Car", "0000000000", "0000000002", "x", "\u202e", "../x", "auto", "maskrcnn"]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=5), inner, max_size=4)),
    max_leaves=12)
vector = st.one_of(st.lists(near, min_size=3, max_size=3), st.lists(near, max_size=4), values)
box = st.fixed_dictionaries(
    {"id": st.sampled_from(["a", "b", "k", "../c", "", "\u00e9"]), "center": vector,
     "size": st.one_of(st.lists(st.floats(min_value=-1, max_value=40), min_size=3, max_size=3), vector),
     "yaw": near},
    optional={"label": st.sampled_from(["Car", "Pedestrian", "Bus", None]) | scalars,
              "track_id": st.integers(min_value=-2, max_value=2**54) | scalars,
              "verified": st.booleans() | scalars, "source": st.sampled_from(["manual", "auto", "robot"]),
              "attributes": values})
revision = st.integers(min_value=0, max_value=6) | scalars
frames = st.sampled_from(["0000000000", "0000000002", "0000000001", "nope"]) | scalars
BODIES = {
    "annotation": st.fixed_dictionaries({"revision": revision, "boxes": st.lists(box, max_size=3)},
                                        optional={"dontcare": values, "painted": values | st.fixed_dictionaries(
                                            {"indices": st.sampled_from(["AAAAAA==", "", "!"]) | scalars,
                                             "semantic": st.sampled_from(["CgA=", ""]) | scalars,
                                             "instance": st.sampled_from(["AAA=", ""]) | scalars})}),
    "restore": st.fixed_dictionaries({"revision": revision, "restore": revision}),
    "oneclick": st.fixed_dictionaries({"point": vector}, optional={"boxes": st.lists(box, max_size=2),
                                                                   "label": scalars}),
    "place": st.fixed_dictionaries({"center": st.lists(near, min_size=2, max_size=2) | vector},
                                   optional={"label": st.sampled_from(["Car", "Truck"]) | scalars,
                                             "size": vector, "yaw": near}),
    "propagate": st.fixed_dictionaries({"to_frame": frames}, optional={"propose_new": scalars}),
    "track_through": st.fixed_dictionaries({"frames": st.integers(min_value=-1, max_value=60) | scalars},
                                           optional={"track_ids": st.lists(st.integers(-2, 2**54)) | values,
                                                     "backward": scalars}),
    "label": st.fixed_dictionaries({"box": box}, optional={"source": scalars, "camera": scalars}),
    "segmentation": st.fixed_dictionaries({}, optional={"source": scalars, "camera": scalars}),
    "interpolate": st.fixed_dictionaries({"track_id": st.integers(-1, 4) | scalars}, optional={"save": scalars}),
    "flip_track": st.fixed_dictionaries({"track_id": st.integers(-1, 4) | scalars, "from_frame": frames}),
    "relabel": st.fixed_dictionaries({"track_id": st.integers(-1, 4) | scalars,
                                      "label": st.sampled_from(["Car", "Van", None]) | scalars},
                                     optional={"skip": frames}),
    "merge": st.fixed_dictionaries({"track_id": st.integers(-1, 4) | scalars, "into": st.integers(-1, 4) | scalars},
                                   optional={"skip": frames, "skip_track_ids": st.lists(st.integers(-1, 4)) | values}),
    "split": st.fixed_dictionaries({"track_id": st.integers(-1, 4) | scalars, "at_frame": frames},
                                   optional={"skip": frames}),
    "restore_frames": st.fixed_dictionaries({"frames": st.dictionaries(frames, st.lists(revision, max_size=3)
                                                                       | values, max_size=3) | values}),
    "prior": st.fixed_dictionaries({"reset": st.booleans() | scalars}),
    "point_labels": st.fixed_dictionaries({}, optional={"boxes": st.lists(box, max_size=2) | values}),
}
ROUTES = [
    ("PUT", f"{FRAME}/annotation"), ("POST", f"{FRAME}/restore"), ("POST", f"{FRAME}/oneclick"),
    ("POST", f"{FRAME}/place"), ("POST", f"{FRAME}/propagate"), ("POST", f"{FRAME}/track_through"),
    ("POST", f"{FRAME}/label"), ("POST", f"{FRAME}/segmentation"), ("POST", f"/api/sequences/{SYN_SEQ}/interpolate"),
    ("POST", f"/api/sequences/{SYN_SEQ}/flip_track"), ("POST", f"/api/sequences/{SYN_SEQ}/tracks/relabel"),
    ("POST", f"/api/sequences/{SYN_SEQ}/tracks/merge"), ("POST", f"/api/sequences/{SYN_SEQ}/tracks/split"),
    ("POST", f"/api/sequences/{SYN_SEQ}/restore_frames"), ("POST", "/api/classes/Car/prior"),
    ("POST", f"{FRAME}/point_labels"),
]


def _body(path):
    """Mostly the route's own shape with generated values; now and then anything at all."""
    route = BODIES[path.rsplit("/", 1)[-1]]
    return st.one_of(route, route, route, st.dictionaries(st.sampled_from(KEYS), values, max_size=5), values)


def _disk(folder) -> str:
    """A digest of the annotations folder: frames, histories, revision logs, the track id counter (a box
    offered unsaved spends no id: a track starts when its box is saved).  Left out: the model caches."""
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and ".cache" not in p.parts):
        digest.update(str(path.relative_to(folder)).encode() + path.read_bytes())
    return digest.hexdigest()


@pytest.fixture(scope="module")
def served(synthetic_root, tmp_path_factory):
    from app import create_app

    annotations = tmp_path_factory.mktemp("fuzz")
    app = create_app({"DATA_DIR": str(synthetic_root), "ANNOTATIONS_DIR": str(annotations), "TESTING": True})
    client = app.test_client()
    saved = {"id": "k", "label": "Car", "center": [12.0, 1.0, -0.9], "size": [4.0, 1.7, 1.5], "yaw": 0.0,
             "track_id": 2}
    assert client.put(f"{FRAME}/annotation", json={"revision": 0, "boxes": [saved]}).status_code == 200
    return client, annotations


@pytest.mark.parametrize("method, path", ROUTES, ids=[p.rsplit("/", 1)[-1] for _, p in ROUTES])
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(data=st.data())
def test_generated_bodies_never_get_a_500_and_change_nothing_unless_answered_200(served, method, path, data):
    client, annotations = served
    body = data.draw(_body(path), label="body")
    before = _disk(annotations)
    reply = client.open(path, method=method, json=body)
    assert reply.status_code != 500, (body, reply.get_json())
    assert reply.is_json or reply.status_code == 200
    if reply.status_code == 202:  # a job: it ends (done or failed, never a 500) before the next body
        assert jobs.finished(client, reply)["state"] in ("done", "failed")
    elif reply.status_code != 200:
        assert _disk(annotations) == before, (body, reply.status_code, reply.get_json())


@pytest.mark.parametrize("method, path", ROUTES, ids=[p.rsplit("/", 1)[-1] for _, p in ROUTES])
def test_a_body_nested_a_thousand_deep_is_a_400(served, method, path):
    client, annotations = served
    before = _disk(annotations)
    deep = "[" * 1000 + "]" * 1000
    for raw in (f'{{"boxes": {deep}}}', deep, '{"a":' * 1000 + "1" + "}" * 1000):
        reply = client.open(path, method=method, data=raw, content_type="application/json")
        assert reply.status_code == 400 and "nests deeper" in reply.get_json()["detail"], reply.get_json()
    assert _disk(annotations) == before
