// Turns a handle drag (a mouse ray) into new box geometry: move, resize one face, rotate.

import * as THREE from 'three';

const MIN_SIZE = 0.1;

// Parameter t of the point of the line (origin + t * dir) nearest to the ray.
function nearestOnLine(origin, dir, ray) {
  const w = origin.clone().sub(ray.origin);
  const b = dir.dot(ray.direction);
  const d = dir.dot(w);
  const e = ray.direction.dot(w);
  const denom = 1 - b * b;
  if (Math.abs(denom) < 1e-6) return null; // looking along the axis
  return (b * e - d) / denom;
}

function groundPoint(ray, z) {
  const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -z);
  return ray.intersectPlane(plane, new THREE.Vector3());
}

export class BoxDragger {
  constructor(box, handle, ray) {
    this.start = structuredClone(box);
    this.handle = handle;
    this.grab = handle === 'move' ? groundPoint(ray, box.center[2]) : null;
  }

  // Returns the changed fields {center, size, yaw}, or null when the ray says nothing.
  update(ray) {
    const box = this.start;
    const [cx, cy, cz] = box.center;
    const centre = new THREE.Vector3(cx, cy, cz);
    if (this.handle === 'rotate') {
      const p = groundPoint(ray, cz);
      if (!p) return null;
      return { yaw: Math.atan2(p.y - cy, p.x - cx) };
    }
    if (this.handle === 'move') {
      const p = groundPoint(ray, cz);
      if (!p || !this.grab) return null;
      return { center: [cx + p.x - this.grab.x, cy + p.y - this.grab.y, cz] };
    }
    const sign = this.handle[0] === '+' ? 1 : -1;
    const axis = { l: 0, w: 1, h: 2 }[this.handle[1]];
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    const dirs = [new THREE.Vector3(c, s, 0), new THREE.Vector3(-s, c, 0), new THREE.Vector3(0, 0, 1)];
    const dir = dirs[axis].multiplyScalar(sign);
    const t = nearestOnLine(centre, dir, ray);
    if (t === null) return null;
    const half = box.size[axis] / 2;
    const size = Math.max(MIN_SIZE, t + half); // the opposite face stays where it is
    const shift = (size - box.size[axis]) / 2;
    const newSize = [...box.size];
    newSize[axis] = size;
    return { size: newSize, center: [cx + dir.x * shift, cy + dir.y * shift, cz + dir.z * shift] };
  }
}
