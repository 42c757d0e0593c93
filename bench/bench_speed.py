"""Speed: ground removal, one-click on a cached frame, the points route (server side).

    python bench/bench_speed.py

Medians over repeated runs on this machine; targets from DESIGN.md.
"""

from __future__ import annotations

import statistics
import tempfile

import numpy as np
from common import figure, median_ms, real_frames

from latte.dataset import load_points
from latte.frame import prepare_frame
from latte.ground import segment_ground
from latte.oneclick import FrameIndex, NoObjectError, one_click
from latte.synthetic import make_scene, make_sequence, write_raw_sequence


def _clicks(points: np.ndarray, index: FrameIndex, n: int, rng: np.random.Generator) -> np.ndarray:
    """Clicks on non-ground points 5-40 m away, as an annotator picks objects."""
    xyz = index.object_xyz
    r = np.hypot(xyz[:, 0], xyz[:, 1])
    candidates = np.flatnonzero((r > 5) & (r < 40) & (xyz[:, 2] > index.ground_model.ground_z(xyz[:, :2]) + 0.4))
    return xyz[rng.choice(candidates, size=min(n, len(candidates)), replace=False)]


def _one_click_ms(index: FrameIndex, clicks: np.ndarray, refused: list[bool] | None = None) -> list[float]:
    """Median ms of each click; ``refused`` gets whether each was refused (NoObjectError)."""
    out = []
    for click in clicks:
        said_no = []

        def run(click=click, said_no=said_no):
            try:
                one_click(index, click)
            except NoObjectError:
                said_no.append(True)
        out.append(median_ms(run, repeat=5, warmup=1))
        if refused is not None:
            refused.append(bool(said_no))
    return out


def _label_clicks(ref, index: FrameIndex) -> np.ndarray:
    """The quality protocol's clicks: the non-ground point nearest each label box centre."""
    from latte.dataset import load_calibration
    from latte.labels.kitti import object_to_box, read_label_file

    if ref.label is None:
        return np.zeros((0, 3))
    calib = load_calibration(ref)
    centres = [object_to_box(o, calib).center for o in read_label_file(ref.label) if not o.is_dontcare]
    xyz = index.object_xyz
    return np.array([xyz[np.argmin(np.linalg.norm(xyz - np.asarray(c), axis=1))] for c in centres])


def row(name: str, value: float, target: str = "", note: str = "") -> None:
    print(f"  {name:<58}{value:8.2f} ms  {target:<10}{note}")
    figure(name, round(value, 3), "ms", target or None)


def main() -> None:
    rng = np.random.default_rng(0)
    ground_ms, object_ms, any_ms, sizes, refused = [], [], [], [], []
    for _, ref in real_frames():
        points = load_points(ref.velodyne)
        sizes.append(len(points))
        ground_ms.append(median_ms(lambda p=points: segment_ground(p)))
        index = prepare_frame(points).index
        object_ms += _one_click_ms(index, _label_clicks(ref, index))
        any_ms += _one_click_ms(index, _clicks(points, index, 5, rng), refused)
    print("speed, medians on this machine")
    if ground_ms:
        row(f"ground removal, real KITTI ({len(ground_ms)} frames, {min(sizes)}-{max(sizes)} pts)",
            statistics.median(ground_ms), "<= 5", f"per frame {min(ground_ms):.2f}-{max(ground_ms):.2f}")
        row(f"one-click on labelled objects, cached real frame ({len(object_ms)})", statistics.median(object_ms),
            "<= 3", f"max {max(object_ms):.1f}")
        row(f"one-click on any non-ground point, real ({len(any_ms)})", statistics.median(any_ms), "",
            f"90th percentile {np.percentile(any_ms, 90):.1f}")
        for name, said_no in (("answered", False), ("refused (walls, trees, clutter)", True)):
            ms = [t for t, r in zip(any_ms, refused, strict=True) if r == said_no]
            if ms:
                row(f"  of them {name} ({len(ms)})", statistics.median(ms), "p90 <= 20" if said_no else "",
                    f"90th percentile {np.percentile(ms, 90):.1f}")
    scene = make_scene(1)
    row(f"ground removal, synthetic ({len(scene.points)} pts)", median_ms(lambda: segment_ground(scene.points)),
        "<= 5")
    index = prepare_frame(scene.points).index
    objects = [o for o in scene.objects if o.is_object and np.count_nonzero(scene.point_ids == o.id) >= 30]
    centres = [index.object_xyz[np.argmin(np.linalg.norm(index.object_xyz - np.asarray(o.box.center), axis=1))]
               for o in objects]
    row(f"one-click on objects, cached synthetic frame ({len(centres)})",
        statistics.median(_one_click_ms(index, np.array(centres))), "<= 3")
    _points_route()


def _points_route() -> None:
    from app import create_app

    targets = []
    real = next(iter(real_frames()), None)
    with tempfile.TemporaryDirectory() as tmp:
        if real is not None:
            seq, ref = real
            app = create_app({"DATA_DIR": str(seq.root), "ANNOTATIONS_DIR": tmp})
            targets.append(("real KITTI", app, f"/api/frames/{seq.id}/{ref.frame_id}/points"))
        write_raw_sequence(make_sequence(seed=1, n_frames=1), f"{tmp}/syn")
        app = create_app({"DATA_DIR": f"{tmp}/syn", "ANNOTATIONS_DIR": f"{tmp}/ann"})
        targets.append(("synthetic", app, "/api/frames/2000_01_01_drive_0001_sync/0000000000/points"))
        for name, app, url in targets:
            client = app.test_client()
            def get(client=client, url=url):
                return client.get(url)
            first = median_ms(get, repeat=1, warmup=0)  # reads the scan, removes the ground, caches
            n = get().headers["X-Point-Count"]
            row(f"points route, {name} ({n} pts), frame cached", median_ms(get), "<= 5",
                f"first request (loading the frame) {first:.1f} ms")


if __name__ == "__main__":
    main()
