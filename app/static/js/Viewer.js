// The 3D view: points from the binary route in one BufferGeometry, boxes, picking and
// handle drags.  It renders on demand (controls 'change', data updates), never in a loop.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/OrbitControls.js';
import { BoxLayer } from './BoxLayer.js';

const PICK_PIXELS = 8;

function heightColour(t, out, i) {
  // Blue (low) through green to red (high).
  const u = Math.min(1, Math.max(0, t));
  out[i] = Math.min(1, Math.max(0, 1.5 - Math.abs(4 * u - 3)));
  out[i + 1] = Math.min(1, Math.max(0, 1.5 - Math.abs(4 * u - 2)));
  out[i + 2] = Math.min(1, Math.max(0, 1.5 - Math.abs(4 * u - 1)));
}

const RUN_GAP = 256; // points between two changed ones that are uploaded with them rather than apart
const MAX_RUNS = 256; // uploads a recolouring makes at most (more: one range over them all)

// A distinct colour per instance id (golden-angle hues), [r, g, b] 0-1: fusion instances, point-label instances.
export function instanceColour(id) {
  const c = new THREE.Color().setHSL(((id * 137.508) % 360) / 360, 0.85, 0.55);
  return [c.r, c.g, c.b];
}

export class Viewer extends EventTarget {
  constructor(container) {
    super();
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x111318);
    this.camera = new THREE.PerspectiveCamera(60, 1, 0.1, 1000);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.requestRender());
    // The wheel stops 1 m from what it looks at and 600 m out (it went to 2e-5 m and 4e9 m: a black view).
    this.controls.minDistance = 1;
    this.controls.maxDistance = 600;
    this.home();
    this.material = new THREE.PointsMaterial({ size: 2.5, sizeAttenuation: false, vertexColors: true });
    this.cloud = null;
    this.boxes = new BoxLayer();
    this.scene.add(this.boxes.group);
    this.reference = new BoxLayer({ readOnly: true });
    this.scene.add(this.reference.group);
    this.preview = new THREE.LineLoop(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xffd740 }));
    this.preview.visible = false;
    this.preview.frustumCulled = false;
    this.scene.add(this.preview);
    this.drawing = false; // the draw tool is on: a left drag draws a footprint on the ground
    this.painting = false; // the point labels' brush is on: a left drag paints (paintstart, paintmove, paintend)
    this.labelColours = null; // Float32Array N x 3: each point's label colour, for the 'labels' colour mode
    this.scene.add(new THREE.GridHelper(100, 20, 0x333333, 0x222222).rotateX(Math.PI / 2));
    this.colourMode = 'height';
    this.showGround = true;
    this.renderCount = 0;
    this.pending = false;
    this.drag = null;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const canvas = this.renderer.domElement;
    canvas.addEventListener('pointerdown', (e) => this.onPointerDown(e));
    canvas.addEventListener('pointermove', (e) => this.onPointerMove(e));
    canvas.addEventListener('pointerup', (e) => this.onPointerUp(e));
  }

  // The start view: from above and behind the sensor, the road 0-40 m ahead filling the view.
  home() {
    this.camera.position.set(2, 0, 25);
    this.controls.target.set(19, 0, 0);
    this.controls.update();
  }

  // Home: straight down over the sensor, the road ahead (+x) up the screen, 0-40 m in view.
  topView() {
    this.camera.position.set(14.99, 0, 70);
    this.controls.target.set(15, 0, 0);
    this.controls.update();
    this.requestRender();
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (!w || !h) return;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender() {
    if (this.pending || !this.cloud) return; // nothing to draw before the first frame's points
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.renderer.render(this.scene, this.camera);
      this.renderCount += 1;
      this.dispatchEvent(new CustomEvent('rendered'));
    });
  }

  // points: Float32Array N x 4 used as it is (no copy); ground: Uint8Array N.
  setPoints(points, ground) {
    if (this.cloud) {
      this.scene.remove(this.cloud);
      this.cloud.geometry.dispose();
    }
    this.points = points;
    this.ground = ground;
    this.groundZ = null;
    const geometry = new THREE.BufferGeometry();
    const interleaved = new THREE.InterleavedBuffer(points, 4);
    geometry.setAttribute('position', new THREE.InterleavedBufferAttribute(interleaved, 3, 0));
    geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array((points.length / 4) * 3), 3));
    this.cloud = new THREE.Points(geometry, this.material);
    this.cloud.frustumCulled = false;
    this.scene.add(this.cloud);
    this.recolour();
  }

  get count() { return this.points ? this.points.length / 4 : 0; }

  setColourMode(mode) { this.colourMode = mode; this.recolour(); }

  // Per-point camera instance ids (Int32Array N, -1 = none) for the 'instance' colour mode.
  setInstances(ids) { this.instances = ids; if (this.colourMode === 'instance') this.recolour(); }

  setShowGround(show) { this.showGround = show; this.recolour(); }

  // The points `indices` only, from labelColours (a brush stroke changes a few hundred points of 120k):
  // those colours, and only the runs of the buffer they lie in, go to the GPU (an aggregated world's
  // points under the brush are spread over its buffer: one range from the first to the last would be most of it).
  recolourPoints(indices) {
    if (!this.cloud || this.colourMode !== 'labels' || !this.labelColours) { this.recolour(); return; }
    const attribute = this.cloud.geometry.attributes.color;
    const colours = attribute.array;
    const g = this.ground;
    const sorted = Int32Array.from(indices).sort();
    if (!sorted.length) return;
    for (const k of sorted) {
      const i = 3 * k;
      const f = g && g[k] ? 0.3 : 1;
      colours[i] = this.labelColours[i] * f; colours[i + 1] = this.labelColours[i + 1] * f;
      colours[i + 2] = this.labelColours[i + 2] * f;
    }
    const runs = [];
    let start = sorted[0];
    let end = sorted[0];
    for (const k of sorted) {
      if (k - end > RUN_GAP) { runs.push([start, end]); start = k; }
      end = k;
    }
    runs.push([start, end]);
    attribute.clearUpdateRanges();
    if (runs.length > MAX_RUNS) attribute.addUpdateRange(3 * sorted[0], 3 * (end - sorted[0] + 1));
    else for (const [lo, hi] of runs) attribute.addUpdateRange(3 * lo, 3 * (hi - lo + 1));
    attribute.needsUpdate = true;
    this.requestRender();
  }

  recolour() {
    if (!this.cloud) return;
    const colours = this.cloud.geometry.attributes.color.array;
    const p = this.points;
    const g = this.ground;
    const n = this.count;
    const visible = [];
    for (let k = 0; k < n; k += 1) {
      const i = 3 * k;
      if (this.colourMode === 'reflectance') {
        const r = p[4 * k + 3];
        colours[i] = colours[i + 1] = colours[i + 2] = 0.25 + 0.75 * r;
      } else if (this.colourMode === 'labels' && this.labelColours) {
        colours[i] = this.labelColours[i]; colours[i + 1] = this.labelColours[i + 1]; colours[i + 2] = this.labelColours[i + 2];
      } else if (this.colourMode === 'instance' && this.instances) {
        const id = this.instances[k];
        if (id < 0) {
          colours[i] = colours[i + 1] = colours[i + 2] = 0.35;
        } else {
          [colours[i], colours[i + 1], colours[i + 2]] = instanceColour(id);
        }
      } else {
        heightColour((p[4 * k + 2] + 2.5) / 4, colours, i);
      }
      if (g && g[k]) {
        colours[i] *= 0.3; colours[i + 1] *= 0.3; colours[i + 2] *= 0.3;
        if (!this.showGround) continue;
      }
      if (!this.showGround) visible.push(k);
    }
    const geometry = this.cloud.geometry;
    geometry.setIndex(this.showGround ? null : visible);
    geometry.attributes.color.needsUpdate = true;
    this.requestRender();
  }

  setBoxes(boxes, selectedId) {
    this.boxes.update(boxes, selectedId);
    this.requestRender();
  }

  // Read-only reference labels (the recording's own), shown or not.
  setReference(boxes, visible) {
    this.reference.update(visible ? boxes : [], null);
    this.requestRender();
  }

  // Look at a box from the sensor's side (the side its points are on), whatever its heading.
  frameBox(box) {
    const [x, y, z] = box.center;
    const distance = Math.max(6, Math.max(...box.size) * 2.5);
    const range = Math.hypot(x, y);
    const from = range > 0.5 ? new THREE.Vector3(x / range, y / range, 0)
      : new THREE.Vector3(Math.cos(box.yaw), Math.sin(box.yaw), 0);
    this.controls.target.set(x, y, z);
    this.camera.position.set(x - from.x * distance, y - from.y * distance, z + distance * 0.7);
    this.controls.update();
    this.requestRender();
  }

  // The ground's height near the sensor (median z of ground points within 20 m), for drawing on it.
  groundLevel() {
    if (this.groundZ !== null) return this.groundZ;
    const zs = [];
    for (let k = 0; k < this.count; k += 7) {
      const x = this.points[4 * k]; const y = this.points[4 * k + 1];
      if (this.ground[k] && x * x + y * y < 400) zs.push(this.points[4 * k + 2]);
    }
    zs.sort((a, b) => a - b);
    this.groundZ = zs.length ? zs[zs.length >> 1] : -1.73; // KITTI's sensor height without ground points
    return this.groundZ;
  }

  // Where a pointer event's ray meets the ground (a horizontal plane at groundLevel()), or null.
  groundPoint(event) {
    const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -this.groundLevel());
    return this.ray(event).ray.intersectPlane(plane, new THREE.Vector3());
  }

  // The direction "up the screen" on the ground: a drawn rectangle's sides follow it.
  screenUpOnGround() {
    const e = this.camera.matrixWorld.elements; // columns: x (right), y (up), z (backwards)
    const v = new THREE.Vector2(e[4] - e[8], e[5] - e[9]);
    return v.lengthSq() > 1e-9 ? v.normalize() : new THREE.Vector2(1, 0);
  }

  // A footprint preview (4 ground corners [x, y]) drawn just above the ground, or none.
  setDrawPreview(corners) {
    this.preview.visible = Boolean(corners);
    if (corners) {
      const z = this.groundLevel() + 0.05;
      this.preview.geometry.setFromPoints(corners.map(([x, y]) => new THREE.Vector3(x, y, z)));
    }
    this.requestRender();
  }

  projectToScreen(xyz) {
    const v = new THREE.Vector3(...xyz).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + ((v.x + 1) / 2) * rect.width, y: rect.top + ((1 - v.y) / 2) * rect.height };
  }

  // Every point on the screen now: {x, y} in client pixels and w, its depth from the camera (<= 0: behind).
  screenPoints() {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const m = new THREE.Matrix4().multiplyMatrices(this.camera.projectionMatrix, this.camera.matrixWorldInverse).elements;
    const p = this.points;
    const n = this.count;
    const x = new Float32Array(n);
    const y = new Float32Array(n);
    const w = new Float32Array(n);
    for (let k = 0; k < n; k += 1) {
      const px = p[4 * k]; const py = p[4 * k + 1]; const pz = p[4 * k + 2];
      const d = m[3] * px + m[7] * py + m[11] * pz + m[15];
      w[k] = d;
      x[k] = rect.left + ((m[0] * px + m[4] * py + m[8] * pz + m[12]) / d + 1) * 0.5 * rect.width;
      y[k] = rect.top + (1 - (m[1] * px + m[5] * py + m[9] * pz + m[13]) / d) * 0.5 * rect.height;
    }
    return { x, y, w };
  }

  // The point under the cursor: nearest on screen within a few pixels, nearest the camera first.
  pickPoint(clientX, clientY) {
    if (!this.points) return null;
    const p = this.points;
    const { x, y, w } = this.screenPoints();
    let best = -1;
    let bestDepth = Infinity;
    for (let k = 0, n = this.count; k < n; k += 1) {
      if (!this.showGround && this.ground && this.ground[k]) continue;
      if (w[k] <= 0 || Math.abs(x[k] - clientX) > PICK_PIXELS || Math.abs(y[k] - clientY) > PICK_PIXELS) continue;
      if (w[k] < bestDepth) { bestDepth = w[k]; best = k; }
    }
    if (best < 0) return null;
    return { index: best, point: [p[4 * best], p[4 * best + 1], p[4 * best + 2]] };
  }

  ray(event) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1);
    const raycaster = new THREE.Raycaster();
    raycaster.setFromCamera(ndc, this.camera);
    return raycaster;
  }

  paintEvent(type, event) {
    this.dispatchEvent(new CustomEvent(type, { detail: { clientX: event.clientX, clientY: event.clientY,
      through: event.shiftKey, fill: event.altKey, lasso: event.ctrlKey || event.metaKey } }));
  }

  onPointerDown(event) {
    if (event.button !== 0) return;
    this.downAt = { x: event.clientX, y: event.clientY };
    if (this.painting) {
      this.paintingDrag = true;
      this.controls.enabled = false;
      this.renderer.domElement.setPointerCapture(event.pointerId);
      this.paintEvent('paintstart', event);
      event.stopPropagation();
      return;
    }
    if (this.drawing) {
      const at = this.groundPoint(event);
      if (!at) return;
      this.drawingDrag = true;
      this.controls.enabled = false;
      this.renderer.domElement.setPointerCapture(event.pointerId);
      this.dispatchEvent(new CustomEvent('drawstart', { detail: { at, up: this.screenUpOnGround() } }));
      event.stopPropagation();
      return;
    }
    const handles = this.boxes.handles.visible ? this.boxes.handles.children : []; // none without a selection
    const hit = this.ray(event).intersectObjects(handles, false)[0];
    if (!hit) return;
    this.drag = { handle: hit.object.userData.handle, boxId: hit.object.userData.boxId, id: performance.now() };
    this.controls.enabled = false;
    this.renderer.domElement.setPointerCapture(event.pointerId);
    this.dispatchEvent(new CustomEvent('dragstart', { detail: this.drag }));
    event.stopPropagation();
  }

  onPointerMove(event) {
    if (this.paintingDrag) { this.paintEvent('paintmove', event); return; }
    if (this.drawingDrag) {
      const at = this.groundPoint(event);
      if (at) this.dispatchEvent(new CustomEvent('drawmove', { detail: { at } }));
      return;
    }
    if (!this.drag) return;
    this.dispatchEvent(new CustomEvent('drag', { detail: { ...this.drag, ray: this.ray(event).ray } }));
  }

  onPointerUp(event) {
    if (this.paintingDrag) {
      this.paintingDrag = false;
      this.controls.enabled = true;
      this.paintEvent('paintend', event);
      return;
    }
    if (this.drawingDrag) {
      this.drawingDrag = false;
      this.controls.enabled = true;
      this.dispatchEvent(new CustomEvent('drawend', { detail: { at: this.groundPoint(event) } }));
      return;
    }
    if (this.drag) {
      this.controls.enabled = true;
      this.dispatchEvent(new CustomEvent('dragend', { detail: this.drag }));
      this.drag = null;
      return;
    }
    const moved = this.downAt && Math.hypot(event.clientX - this.downAt.x, event.clientY - this.downAt.y) > 4;
    if (event.button !== 0 || moved) return;
    const boxHit = this.ray(event).intersectObjects(this.boxes.pickables, false)[0];
    this.dispatchEvent(new CustomEvent('pointclick', {
      detail: { clientX: event.clientX, clientY: event.clientY, boxId: boxHit ? boxHit.object.userData.boxId : null },
    }));
  }
}
