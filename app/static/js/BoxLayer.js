// Draws the frame's boxes (edges, a heading tick) and the selected box's edit handles.
// What a box is shows in its colour (its class); how sure it is in its style: a tracked box
// not yet verified is dashed and lightly filled, a predicted one (not re-found on the
// points) is hot magenta, dashed and filled, so it stands out from above and from the side.

import * as THREE from 'three';

const COLOURS = {
  Car: 0x4fc3f7, Van: 0x81c784, Truck: 0xffb74d, Pedestrian: 0xf06292,
  Person_sitting: 0xba68c8, Cyclist: 0xfff176, Tram: 0xa1887f, Misc: 0x90a4ae,
};
const SELECTED = 0xffffff;
const UNKNOWN = 0xbdbdbd;
export const PREDICTED = 0xff3df5;
export const REFERENCE = 0xe8e8e8;
const DASH = { dashSize: 0.14, gapSize: 0.08 }; // in the unit box's edge lengths: ~4-7 dashes an edge

// 'solid', 'tracked' (unverified, re-found) or 'predicted' (unverified, not re-found).
export function boxStyle(box) {
  if (box.verified || box.source !== 'tracked') return 'solid';
  return box.attributes?.predicted ? 'predicted' : 'tracked';
}

const unitEdges = new THREE.EdgesGeometry(new THREE.BoxGeometry(1, 1, 1));
const unitBox = new THREE.BoxGeometry(1, 1, 1);
const handleGeometry = new THREE.SphereGeometry(1, 12, 8);

export class BoxLayer {
  // readOnly: reference labels, drawn in one light colour, never picked or edited.
  constructor({ readOnly = false } = {}) {
    this.readOnly = readOnly;
    this.group = new THREE.Group();
    this.handles = new THREE.Group();
    this.group.add(this.handles);
    this.pickables = [];
  }

  static colour(box, selected) {
    if (selected) return SELECTED;
    if (boxStyle(box) === 'predicted') return PREDICTED;
    return COLOURS[box.label] ?? UNKNOWN;
  }

  update(boxes, selectedId) {
    for (const child of [...this.group.children]) {
      if (child !== this.handles) {
        this.group.remove(child);
        child.traverse((o) => {
          o.material?.dispose();
          if (o.userData.ownGeometry) o.geometry.dispose();
        });
      }
    }
    this.pickables = [];
    for (const box of boxes) {
      const selected = box.id === selectedId;
      const object = new THREE.Group();
      object.position.set(...box.center);
      object.rotation.z = box.yaw;
      const colour = this.readOnly ? REFERENCE : BoxLayer.colour(box, selected);
      const style = this.readOnly ? 'reference' : boxStyle(box);
      const dashed = style !== 'solid';
      const material = dashed
        ? new THREE.LineDashedMaterial({ color: colour, ...DASH })
        : new THREE.LineBasicMaterial({ color: colour });
      const edges = new THREE.LineSegments(unitEdges, material);
      edges.scale.set(...box.size);
      if (dashed) edges.computeLineDistances();
      object.add(edges);
      if (style === 'tracked' || style === 'predicted') {
        const fill = new THREE.Mesh(unitBox, new THREE.MeshBasicMaterial({
          color: colour, transparent: true, opacity: style === 'predicted' ? 0.3 : 0.16, depthWrite: false,
        }));
        fill.scale.set(...box.size);
        object.add(fill);
      }
      // The heading: a tick from the centre through the front face.
      const [l] = box.size;
      const tick = new THREE.BufferGeometry().setFromPoints([
        new THREE.Vector3(0, 0, 0), new THREE.Vector3(l / 2 + 0.5, 0, 0),
      ]);
      const tickLine = new THREE.Line(tick, new THREE.LineBasicMaterial({ color: colour }));
      tickLine.userData.ownGeometry = true;
      object.add(tickLine);
      if (this.readOnly) {
        this.group.add(object);
        continue;
      }
      const pick = new THREE.Mesh(unitBox, new THREE.MeshBasicMaterial({ visible: false }));
      pick.scale.set(...box.size);
      pick.userData = { boxId: box.id };
      object.add(pick);
      this.pickables.push(pick);
      this.group.add(object);
    }
    if (!this.readOnly) this.updateHandles(boxes.find((b) => b.id === selectedId) || null);
  }

  // Handles: one on each side face and the top (resize), one ahead of the box (rotate).
  updateHandles(box) {
    for (const child of [...this.handles.children]) {
      this.handles.remove(child);
      child.material.dispose();
    }
    if (!box) return;
    const [l, w, h] = box.size;
    const specs = [
      ['+l', [l / 2, 0, 0], 0xff5252], ['-l', [-l / 2, 0, 0], 0xff5252],
      ['+w', [0, w / 2, 0], 0x69f0ae], ['-w', [0, -w / 2, 0], 0x69f0ae],
      ['+h', [0, 0, h / 2], 0x448aff], ['rotate', [l / 2 + 0.8, 0, 0], 0xffd740],
      ['move', [0, 0, h / 2 + 0.6], 0xffffff],
    ];
    const radius = Math.max(0.08, Math.min(l, w, h) * 0.08);
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    for (const [kind, [x, y, z], colour] of specs) {
      const mesh = new THREE.Mesh(handleGeometry, new THREE.MeshBasicMaterial({ color: colour }));
      mesh.scale.setScalar(kind === 'rotate' ? radius * 1.4 : radius);
      mesh.position.set(box.center[0] + c * x - s * y, box.center[1] + s * x + c * y, box.center[2] + z);
      mesh.userData = { handle: kind, boxId: box.id };
      this.handles.add(mesh);
    }
  }
}
