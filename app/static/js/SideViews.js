// Top, side and front views of the selected box (orthographic, aligned to it) for precise edits.

import * as THREE from 'three';

const VIEWS = [
  { name: 'top', eye: [0, 0, 1], up: [1, 0, 0], span: (l, w) => [w, l] },
  { name: 'side', eye: [0, 1, 0], up: [0, 0, 1], span: (l, w, h) => [l, h] },
  { name: 'front', eye: [1, 0, 0], up: [0, 0, 1], span: (l, w, h) => [w, h] },
];

export class SideViews {
  constructor(container, editor, viewer) {
    this.container = container;
    this.editor = editor;
    this.viewer = viewer;
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.renderer.setScissorTest(true);
    container.appendChild(this.renderer.domElement);
    this.cameras = VIEWS.map(() => new THREE.OrthographicCamera(-1, 1, 1, -1, 0.01, 100));
    new ResizeObserver(() => this.render()).observe(container);
    editor.addEventListener('selectionChanged', () => this.render());
    editor.addEventListener('boxesChanged', () => this.render());
    editor.addEventListener('frameLoaded', () => this.render());
  }

  render() {
    const box = this.editor.selected;
    const { clientWidth: width, clientHeight: height } = this.container;
    this.container.classList.toggle('empty', !box);
    if (!box || !width || !height) return;
    this.renderer.setSize(width, height);
    const paneW = width / VIEWS.length;
    const [l, w, h] = box.size;
    const c = Math.cos(box.yaw);
    const s = Math.sin(box.yaw);
    const toWorld = ([x, y, z]) => new THREE.Vector3(c * x - s * y, s * x + c * y, z);
    const centre = new THREE.Vector3(...box.center);
    VIEWS.forEach((view, k) => {
      const camera = this.cameras[k];
      const [spanX, spanY] = view.span(l, w, h);
      const aspect = paneW / height;
      const half = Math.max(spanX / aspect, spanY) * 0.75 + 0.3;
      camera.left = -half * aspect;
      camera.right = half * aspect;
      camera.top = half;
      camera.bottom = -half;
      camera.position.copy(centre).add(toWorld(view.eye).multiplyScalar(20));
      camera.up.copy(toWorld(view.up));
      camera.lookAt(centre);
      camera.near = 20 - Math.max(l, w, h);
      camera.far = 20 + Math.max(l, w, h);
      camera.updateProjectionMatrix();
      this.renderer.setViewport(k * paneW, 0, paneW, height);
      this.renderer.setScissor(k * paneW, 0, paneW, height);
      this.renderer.render(this.viewer.scene, camera);
    });
  }
}
