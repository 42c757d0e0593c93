"""The synthetic camera: a KITTI-like calibration, objects drawn with a depth buffer (exact masks)."""

from __future__ import annotations

import cv2
import numpy as np

from latte.calibration import KITTI_IMAGE_SIZE, Calibration
from latte.synthetic.scene import GroundShape, SceneObject


def kitti_like_calibration() -> Calibration:
    """Return a calibration shaped like KITTI's (camera 0.27 m ahead of and 0.08 m below the LiDAR)."""
    P2 = np.array([[721.5, 0.0, 609.6, 44.9], [0.0, 721.5, 172.9, 0.2], [0.0, 0.0, 1.0, 0.003]])
    T = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.08], [1.0, 0.0, 0.0, -0.27], [0.0, 0.0, 0.0, 1.0]])
    return Calibration(P2=P2, R0_rect=np.eye(3), T_cam_velo=T, image_size=KITTI_IMAGE_SIZE)


def _clip_near(polygon: np.ndarray, near: float = 0.5) -> np.ndarray:
    """Clip a convex (K, 3) polygon in camera coordinates to depth >= ``near`` (one Sutherland-Hodgman pass)."""
    out = []
    for i in range(len(polygon)):
        a, b = polygon[i], polygon[(i + 1) % len(polygon)]
        if a[2] >= near:
            out.append(a)
        if (a[2] - near) * (b[2] - near) < 0:
            out.append(a + (near - a[2]) / (b[2] - a[2]) * (b - a))
    return np.array(out)


FACES = ([0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7])  # of Box3D.corners()


def render_camera(
    objects: list[SceneObject], calibration: Calibration, ground: GroundShape
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Render the camera image (H, W, 3) uint8 RGB and each object's visible mask (H, W) bool."""
    width, height = calibration.image_size or KITTI_IMAGE_SIZE
    image = np.zeros((height, width, 3), dtype=np.uint8)
    rows = np.linspace(0, 1, height)[:, None]
    horizon = int(calibration.P2[1, 2])
    sky = (np.array([150, 190, 235]) * (1 - 0.3 * rows)).astype(np.uint8)
    road = (np.array([95, 95, 100]) + 40 * rows).astype(np.uint8)
    image[:] = np.where(np.arange(height)[:, None] < horizon, sky, road)[:, None, :]
    owner = np.full((height, width), -1, dtype=np.int32)
    # A depth buffer: each face's pixels take the depth of its plane there, the nearest wins.  (A
    # painter's order by object centre drew a 30 m wall, whose centre is near, over the cars
    # standing in front of it.)
    nearest = np.full((height, width), np.inf)
    m_inv, p4 = np.linalg.inv(calibration.P2[:, :3]), calibration.P2[:, 3]
    for obj in objects:
        for part in obj.parts():
            rect = calibration.velo_to_rect(part.corners())
            for k, face in enumerate(FACES):
                polygon = _clip_near(rect[face])
                if len(polygon) < 3:
                    continue
                normal = np.cross(polygon[1] - polygon[0], polygon[2] - polygon[0])
                uv, _ = calibration.project_rect(polygon)
                poly = np.round(uv).astype(np.int32)
                x0, y0 = np.maximum(poly.min(axis=0), 0)
                x1, y1 = np.minimum(poly.max(axis=0), (width - 1, height - 1))
                if x0 > x1 or y0 > y1 or not np.any(normal):
                    continue
                tile = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=np.uint8)
                cv2.fillConvexPoly(tile, poly - (x0, y0), 1)
                # The plane n.X = n.X0 met by each pixel's ray X = M^-1 (w (u, v, 1) - p4): its depth w - p4_z.
                a = normal @ m_inv
                u, v = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
                with np.errstate(divide="ignore", invalid="ignore"):
                    depth = (normal @ polygon[0] + a @ p4) / (a[0] * u + a[1] * v + a[2]) - p4[2]
                window = (slice(y0, y1 + 1), slice(x0, x1 + 1))
                win = tile.astype(bool) & (depth > 0) & (depth < nearest[window])
                nearest[window][win] = depth[win]
                owner[window][win] = int(obj.id)
                shade = 0.7 + 0.15 * (k % 3)
                image[window][win] = tuple(int(c * shade) for c in obj.colour)
    masks = {o.id: owner == o.id for o in objects if o.is_object and np.any(owner == o.id)}
    return image, masks
