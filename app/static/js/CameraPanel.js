// The camera image with the frame's boxes projected on it, and the two fusion panels.

import { ApiError } from './api.js';
import { BoxLayer } from './BoxLayer.js';

const EDGES = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]];

function corners(box) {
  const [l, w, h] = box.size;
  const c = Math.cos(box.yaw);
  const s = Math.sin(box.yaw);
  const out = [];
  for (const z of [-h / 2, h / 2]) {
    for (const [x, y] of [[l / 2, w / 2], [-l / 2, w / 2], [-l / 2, -w / 2], [l / 2, -w / 2]]) {
      out.push([box.center[0] + c * x - s * y, box.center[1] + s * x + c * y, box.center[2] + z]);
    }
  }
  return out;
}

// LiDAR point -> pixel through T_rect_velo then P2; null behind the camera.
export function project(calibration, xyz) {
  const T = calibration.T_rect_velo;
  const P = calibration.P2;
  const r = [0, 1, 2].map((i) => T[i][0] * xyz[0] + T[i][1] * xyz[1] + T[i][2] * xyz[2] + T[i][3]);
  const q = [0, 1, 2].map((i) => P[i][0] * r[0] + P[i][1] * r[1] + P[i][2] * r[2] + P[i][3]);
  if (q[2] <= 0.1) return null;
  return [q[0] / q[2], q[1] / q[2]];
}

export class CameraPanel {
  constructor(element, editor) {
    this.element = element;
    this.editor = editor;
    this.image = element.querySelector('img.camera');
    this.overlay = element.querySelector('canvas.overlay');
    this.message = element.querySelector('.camera-message');
    this.masks = element.querySelector('.masks');
    this.crop = element.querySelector('.crop');
    this.image.addEventListener('load', () => this.draw());
    this.image.addEventListener('error', () => {
      this.message.textContent = 'This frame has no camera image.';
      this.overlay.width = 0;
    });
    editor.addEventListener('frameLoaded', () => this.load());
    editor.addEventListener('boxesChanged', () => this.draw());
    editor.addEventListener('selectionChanged', () => this.draw());
    element.querySelector('button.show-masks').addEventListener('click', () => this.showMasks());
    element.querySelector('button.show-crop').addEventListener('click', () => this.showCrop());
  }

  load() {
    this.message.textContent = '';
    this.masks.textContent = '';
    this.crop.textContent = '';
    this.image.src = this.editor.api.imageUrl(this.editor.seq, this.editor.frame);
  }

  draw() {
    const { calibration } = this.editor;
    if (!this.image.naturalWidth) return;
    this.overlay.width = this.image.naturalWidth;
    this.overlay.height = this.image.naturalHeight;
    const ctx = this.overlay.getContext('2d');
    ctx.clearRect(0, 0, this.overlay.width, this.overlay.height);
    if (!calibration) {
      this.message.textContent = 'No calibration for this frame: boxes cannot be drawn on the image.';
      return;
    }
    for (const box of this.editor.boxes) {
      const pts = corners(box).map((c) => project(calibration, c));
      if (pts.some((p) => p === null)) continue;
      const selected = box.id === this.editor.selectedId;
      ctx.strokeStyle = `#${BoxLayer.colour(box, selected).toString(16).padStart(6, '0')}`;
      ctx.lineWidth = selected ? 3 : 1.5;
      ctx.beginPath();
      for (const [a, b] of EDGES) {
        ctx.moveTo(...pts[a]);
        ctx.lineTo(...pts[b]);
      }
      ctx.stroke();
    }
  }

  explain(target, error, what) {
    if (error instanceof ApiError && (error.status === 404 || error.status === 405)) {
      target.textContent = `${what} is not available on this server yet: camera fusion is not installed.`;
    } else if (error instanceof ApiError && error.status === 503) {
      target.textContent = `${what} is unavailable: ${error.message}`;
    } else {
      target.textContent = `${what} failed: ${error.message}`;
    }
  }

  async showMasks() {
    this.masks.textContent = 'Running Mask R-CNN…';
    try {
      const result = await this.editor.api.segmentation(this.editor.seq, this.editor.frame);
      const img = document.createElement('img');
      img.src = result.masked_image_url;
      img.alt = 'Mask R-CNN instances';
      this.masks.replaceChildren(img);
    } catch (error) {
      this.explain(this.masks, error, 'Mask R-CNN labels');
    }
  }

  async showCrop() {
    const box = this.editor.selected;
    if (!box) {
      this.crop.textContent = 'Select a box first.';
      return;
    }
    try {
      const result = await this.editor.api.label(this.editor.seq, this.editor.frame, box);
      if (!result.in_fov) {
        this.crop.textContent = 'This box is outside the camera view.';
        return;
      }
      const img = document.createElement('img');
      img.src = result.crop_url;
      img.alt = 'object from image';
      this.crop.replaceChildren(img);
    } catch (error) {
      this.explain(this.crop, error, 'Object from image');
    }
  }
}
