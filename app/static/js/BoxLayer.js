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
new THREE.LineSegments(unitEdges).computeLineDistances(); // once: the dashes of every tracked box
const unitBox = new THREE.BoxGeometry(1, 1, 1);
// The heading tick: from the centre through the front face, in a unit box's coordinates
// (scaled with the box, so one shared geometry serves every box).
const tickGeometry = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(0.5, 0, 0)]);
const handleGeometry = new THREE.SphereGeometry(1, 12, 8);

export class BoxLayer {
  // readOnly: reference labels, drawn in one light colour, never picked or edited.
  constructor({ readOnly = false } = {}) {
    this.readOnly = readOnly;
    this.group = new THREE.Group();
    this.handles = new THREE.Group();
    this.group.add(this.handles);
    this.pickables = [];
    this.drawn = new Map(); // box id -> {object, edges, fill, tick, pick, look}: updated in place
    this.sureScore = 1; // the server's class table says from which score a proposal is sure
  }

  static colour(box, selected) {
    if (selected) return SELECTED;
    if (boxStyle(box) === 'predicted') return PREDICTED;
    return COLOURS[box.label] ?? UNKNOWN;
  }

  // Show `boxes`: a box already drawn moves and recolours in place; only its look (style,
  // colour) changing makes new materials, and a box gone is disposed.  A drag moving one
  // box touches one object, not every box.
  update(boxes, selectedId) {
    const seen = new Set();
    for (const box of boxes) {
      seen.add(box.id);
      const colour = this.readOnly ? REFERENCE : BoxLayer.colour(box, box.id === selectedId);
      const style = this.readOnly ? 'reference' : boxStyle(box);
      const dim = !box.verified && box.source === 'auto' && box.attributes?.score < this.sureScore; // an unsure proposal
      const look = `${style}:${colour}:${dim}`;
      let drawn = this.drawn.get(box.id);
      if (drawn && drawn.look !== look) {
        this.remove(box.id);
        drawn = null;
      }
      if (!drawn) drawn = this.add(box, style, colour, look, dim);
      drawn.object.position.set(...box.center);
      drawn.object.rotation.z = box.yaw;
      drawn.body.scale.set(...box.size);
      // The tick reaches 0.5 m past the front face whatever the length.
      drawn.tick.scale.set((box.size[0] / 2 + 0.5) / 0.5, 1, 1);
    }
    for (const id of [...this.drawn.keys()]) if (!seen.has(id)) this.remove(id);
    this.pickables = [...this.drawn.values()].map((d) => d.pick).filter(Boolean);
    if (!this.readOnly) this.updateHandles(boxes.find((b) => b.id === selectedId) || null);
  }

  add(box, style, colour, look, dim = false) {
    const object = new THREE.Group();
    const body = new THREE.Group(); // scaled to the box's size
    object.add(body);
    const dashed = style !== 'solid';
    const faint = dim ? { transparent: true, opacity: 0.4 } : {};
    const material = dashed
      ? new THREE.LineDashedMaterial({ color: colour, ...DASH, ...faint })
      : new THREE.LineBasicMaterial({ color: colour, ...faint });
    const edges = new THREE.LineSegments(unitEdges, material);
    body.add(edges);
    if (style === 'tracked' || style === 'predicted') {
      body.add(new THREE.Mesh(unitBox, new THREE.MeshBasicMaterial({
        color: colour, transparent: true, opacity: style === 'predicted' ? 0.3 : 0.16, depthWrite: false,
      })));
    }
    const tick = new THREE.Line(tickGeometry, new THREE.LineBasicMaterial({ color: colour }));
    object.add(tick);
    let pick = null;
    if (!this.readOnly) {
      pick = new THREE.Mesh(unitBox, new THREE.MeshBasicMaterial({ visible: false }));
      pick.userData = { boxId: box.id };
      body.add(pick);
    }
    this.group.add(object);
    const drawn = { object, body, edges, tick, pick, look };
    this.drawn.set(box.id, drawn);
    return drawn;
  }

  // Geometries are shared (unit box, edges, tick); each box's materials are its own.
  remove(id) {
    const drawn = this.drawn.get(id);
    if (!drawn) return;
    this.group.remove(drawn.object);
    drawn.object.traverse((o) => o.material?.dispose());
    this.drawn.delete(id);
  }

  // Handles: one on each side face and the top (resize), one ahead of the box (rotate);
  // made once, moved to the selected box.
  updateHandles(box) {
    this.handles.visible = Boolean(box);
    if (!box) return;
    const [l, w, h] = box.size;
    const specs = [
      ['+l', [l / 2, 0, 0], 0xff5252], ['-l', [-l / 2, 0, 0], 0xff5252],
      ['+w', [0, w / 2, 0], 0x69f0ae], ['-w', [0, -w / 2, 0], 0x69f0ae],
      ['+h', [0, 0, h / 2], 0x448aff], ['rotate', [l / 2 + 0.8, 0, 0], 0xffd740],
      ['move', [0, 0, h / 2 + 0.6], 0xffffff],
    ];
    if (this.handles.children.length === 0) {
      for (const [kind, , colour] of specs) {
        const mesh = new THREE.Mesh(handleGeometry, new THREE.MeshBasicMaterial({ color: colour }));
        mesh.userData = { handle: kind, boxId: null };
        this.handles.add(mesh);
      }
    }
    const radius = Math.max(0.08, Math.min(l, w, h) * 0.08);
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    specs.forEach(([kind, [x, y, z]], k) => {
      const mesh = this.handles.children[k];
      mesh.scale.setScalar(kind === 'rotate' ? radius * 1.4 : radius);
      mesh.position.set(box.center[0] + c * x - s * y, box.center[1] + s * x + c * y, box.center[2] + z);
      mesh.userData.boxId = box.id;
    });
  }
}
