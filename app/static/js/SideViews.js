// Top, side and front views of the selected box (orthographic, aligned to it) for precise
// edits: drag an edge to move that face (the opposite one stays), drag inside to move the box.
// With the draw tool on, a drag in the top view draws a new box's footprint, aligned to this box.

import * as THREE from 'three';
import { SetBoxCommand } from './commands/SetBoxCommand.js';

// eye and up in box coordinates; axes: the box axes seen across and up the pane.
const VIEWS = [
  { name: 'top', eye: [0, 0, 1], up: [1, 0, 0], axes: [1, 0] },
  { name: 'side', eye: [0, 1, 0], up: [0, 0, 1], axes: [0, 2] },
  { name: 'front', eye: [1, 0, 0], up: [0, 0, 1], axes: [1, 2] },
];
const EDGE_PIXELS = 7;
const MIN_SIZE = 0.1;

export class SideViews {
  constructor(container, editor, viewer) {
    this.container = container;
    this.editor = editor;
    this.viewer = viewer;
    // The WebGL context is made when a box is first selected: none is spent on page start.
    this.canvas = document.createElement('canvas');
    this.gl = null;
    container.appendChild(this.canvas);
    this.cameras = VIEWS.map(() => new THREE.OrthographicCamera(-1, 1, 1, -1, 0.01, 100));
    this.drag = null;
    this.drawTool = null; // set by main.js: the draw tool, when the page has one
    this.drawing = null;
    new ResizeObserver(() => this.render()).observe(container);
    editor.addEventListener('selectionChanged', () => this.render());
    editor.addEventListener('boxesChanged', () => this.render());
    editor.addEventListener('frameLoaded', () => this.render());
    const { canvas } = this;
    canvas.addEventListener('pointerdown', (e) => this.onDown(e));
    canvas.addEventListener('pointermove', (e) => this.onMove(e));
    canvas.addEventListener('pointerup', (e) => {
      if (this.drawing) this.drawTool.finish(this.groundXY(e, this.drawing));
      this.drawing = null;
      this.drag = null;
      this.render();
    });
  }

  get renderer() {
    if (!this.gl) {
      this.gl = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: false, preserveDrawingBuffer: true });
      this.gl.setScissorTest(true);
    }
    return this.gl;
  }

  render() {
    const box = this.editor.selected;
    const { clientWidth: width, clientHeight: height } = this.container;
    this.container.classList.toggle('empty', !box);
    if (!box || !width || !height) return;
    this.renderer.setSize(width, height);
    const paneW = width / VIEWS.length;
    const size = Math.max(...box.size);
    VIEWS.forEach((view, k) => {
      const camera = this.cameras[k];
      if (this.drag) {
        // Cameras hold still while dragging, so the pointer keeps its meaning.
        this.renderer.setViewport(k * paneW, 0, paneW, height);
        this.renderer.setScissor(k * paneW, 0, paneW, height);
        this.renderer.render(this.viewer.scene, camera);
        return;
      }
      const [across, up] = view.axes;
      const aspect = paneW / height;
      const half = Math.max(box.size[across] / aspect, box.size[up]) * 0.75 + 0.3;
      Object.assign(camera, { left: -half * aspect, right: half * aspect, top: half, bottom: -half });
      camera.position.copy(this.toWorld(box, view.eye.map((v) => v * 20)));
      camera.up.copy(this.toWorld(box, view.up, false));
      camera.lookAt(new THREE.Vector3(...box.center));
      camera.near = 20 - size;
      camera.far = 20 + size;
      camera.updateProjectionMatrix();
      this.renderer.setViewport(k * paneW, 0, paneW, height);
      this.renderer.setScissor(k * paneW, 0, paneW, height);
      this.renderer.render(this.viewer.scene, camera);
    });
  }

  // Box coordinates -> LiDAR frame (a direction when `point` is false).
  toWorld(box, [x, y, z], point = true) {
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    const v = new THREE.Vector3(c * x - s * y, s * x + c * y, z);
    return point ? v.add(new THREE.Vector3(...box.center)) : v;
  }

  // A pointer position -> {pane, local: coordinates in `box`'s frame on the view plane, perPixel}.
  locate(event, box = this.editor.selected) {
    const rect = this.canvas.getBoundingClientRect();
    const paneW = rect.width / VIEWS.length;
    const k = Math.min(VIEWS.length - 1, Math.floor((event.clientX - rect.left) / paneW));
    const camera = this.cameras[k];
    const nx = ((event.clientX - rect.left - k * paneW) / paneW) * 2 - 1;
    const ny = -((event.clientY - rect.top) / rect.height) * 2 + 1;
    const world = new THREE.Vector3(nx, ny, 0).unproject(camera);
    const d = world.sub(new THREE.Vector3(...box.center));
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    const local = [c * d.x + s * d.y, -s * d.x + c * d.y, d.z];
    return { k, local, perPixel: (camera.top - camera.bottom) / rect.height };
  }

  // A pointer position in the top view -> [x, y] in the LiDAR frame (measured against `box`).
  groundXY(event, box) {
    const { local } = this.locate(event, box);
    const world = this.toWorld(box, [local[0], local[1], 0]);
    return [world.x, world.y];
  }

  onDown(event) {
    const box = this.editor.selected;
    if (!box || event.button !== 0) return;
    const { k, local, perPixel } = this.locate(event);
    if (this.drawTool?.active) {
      if (k !== 0) return; // footprints are drawn in the top view only
      this.drawing = structuredClone(box);
      this.drawTool.begin(this.groundXY(event, box), [Math.cos(box.yaw), Math.sin(box.yaw)]);
      this.canvas.setPointerCapture(event.pointerId);
      return;
    }
    const tolerance = EDGE_PIXELS * perPixel;
    let grip = null;
    for (const axis of VIEWS[k].axes) {
      for (const sign of [1, -1]) {
        const other = VIEWS[k].axes.find((a) => a !== axis);
        const onEdge = Math.abs(local[axis] - (sign * box.size[axis]) / 2) < tolerance;
        const alongIt = Math.abs(local[other]) <= box.size[other] / 2 + tolerance;
        if (onEdge && alongIt) grip = { axis, sign };
      }
    }
    const inside = VIEWS[k].axes.every((a) => Math.abs(local[a]) <= box.size[a] / 2);
    if (!grip && !inside) return;
    this.drag = { k, grip, start: structuredClone(box), from: local, id: performance.now() };
    this.canvas.setPointerCapture(event.pointerId);
  }

  onMove(event) {
    if (this.drawing) {
      this.drawTool.update(this.groundXY(event, this.drawing));
      this.render();
      return;
    }
    if (!this.drag || !this.editor.selected) return;
    const { k, grip, start, from, id } = this.drag;
    const { local } = this.locate(event, start); // measured against the box as the drag found it
    const delta = [0, 1, 2].map((a) => (VIEWS[k].axes.includes(a) ? local[a] - from[a] : 0));
    let changes;
    if (grip) {
      const size = [...start.size];
      size[grip.axis] = Math.max(MIN_SIZE, start.size[grip.axis] + grip.sign * delta[grip.axis]);
      const move = [0, 0, 0];
      move[grip.axis] = (grip.sign * (size[grip.axis] - start.size[grip.axis])) / 2;
      changes = { size, center: this.toWorld(start, move).toArray() };
    } else {
      changes = { center: this.toWorld(start, delta).toArray() };
    }
    this.editor.execute(new SetBoxCommand(this.editor, start.id, changes, `side-${id}`));
  }
}
