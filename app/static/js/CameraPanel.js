// The camera image with the frame's boxes projected on it, and the two fusion panels.

import { ApiError } from './api.js';
import { BoxLayer, boxStyle } from './BoxLayer.js';
import { SetBoxCommand } from './commands/SetBoxCommand.js';

const SOURCE_NAMES = { masks: 'the masks file', maskrcnn: 'Mask R-CNN', classifier: 'the crop classifier' };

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

// LiDAR point -> pixel through T_rect_velo then P2; null nearer the camera than the server's
// near plane (calibration.near, the rule every projection of the tool uses).
export function project(calibration, xyz) {
  const T = calibration.T_rect_velo;
  const P = calibration.P2;
  const r = [0, 1, 2].map((i) => T[i][0] * xyz[0] + T[i][1] * xyz[1] + T[i][2] * xyz[2] + T[i][3]);
  if (r[2] < calibration.near) return null;
  const q = [0, 1, 2].map((i) => P[i][0] * r[0] + P[i][1] * r[1] + P[i][2] * r[2] + P[i][3]);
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
    this.cameraLabel = element.querySelector('.camera-label');
    this.source = element.querySelector('select.mask-source');
    this.wrap = element.querySelector('.image-wrap');
    this.image.addEventListener('load', () => { this.wrap.classList.remove('no-image'); this.draw(); });
    this.image.addEventListener('error', () => {
      // Nothing of the image stays on the page: no empty canvas over the buttons below.
      this.wrap.classList.add('no-image');
      this.message.textContent = 'This frame has no camera image.';
    });
    editor.addEventListener('frameLoaded', () => this.load());
    editor.addEventListener('boxesChanged', () => this.draw());
    editor.addEventListener('selectionChanged', () => this.draw());
    element.querySelector('button.show-masks').addEventListener('click', () => this.showMasks());
    element.querySelector('button.show-crop').addEventListener('click', () => this.showCrop());
    this.source.addEventListener('change', () => { if (this.masks.firstChild) this.showMasks(); });
  }

  get maskSource() { return this.source.value; }

  load() {
    this.message.textContent = '';
    this.masks.textContent = '';
    this.crop.textContent = '';
    this.cameraLabel.replaceChildren();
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
      const style = boxStyle(box);
      ctx.strokeStyle = `#${BoxLayer.colour(box, selected).toString(16).padStart(6, '0')}`;
      ctx.lineWidth = selected || style === 'predicted' ? 3 : 2;
      ctx.setLineDash(style === 'solid' ? [] : [10, 6]);
      ctx.beginPath();
      for (const [a, b] of EDGES) {
        ctx.moveTo(...pts[a]);
        ctx.lineTo(...pts[b]);
      }
      ctx.stroke();
    }
  }

  // One short line that says what to do; the server's whole reason behind a disclosure.
  explain(target, error, what) {
    const line = document.createElement('p');
    line.className = 'notice';
    if (error instanceof ApiError && error.status === 503) {
      line.textContent = this.maskSource === 'maskrcnn'
        ? 'No Mask R-CNN weights: run `latte weights download --maskrcnn` or start with --maskrcnn-weights FILE.'
        : 'No camera masks for this frame: add instances/<frame>.json (latte prelabel) or Mask R-CNN weights.';
    } else if (error instanceof ApiError && error.status === 404) {
      line.textContent = `${what}: this frame has no camera image.`;
    } else {
      line.textContent = `${what} failed.`;
    }
    const details = document.createElement('details');
    const summary = document.createElement('summary');
    summary.textContent = 'details';
    details.append(summary, error.message);
    target.replaceChildren(line, details);
  }

  async showMasks() {
    this.masks.textContent = this.maskSource === 'masks' ? 'Reading the masks…' : 'Segmenting (Mask R-CNN takes seconds on a CPU)…';
    try {
      const result = await this.editor.api.segmentation(this.editor.seq, this.editor.frame, this.maskSource);
      const img = document.createElement('img');
      img.src = result.masked_image_url;
      img.alt = 'camera instance masks';
      const note = document.createElement('small');
      note.textContent = `${result.instances.length} instance(s) from ${SOURCE_NAMES[result.source]}`;
      this.masks.replaceChildren(img, note);
    } catch (error) {
      this.explain(this.masks, error, 'Camera masks');
    }
  }

  async showCrop() {
    const box = this.editor.selected;
    if (!box) {
      this.crop.textContent = 'Select a box first.';
      return;
    }
    this.cameraLabel.replaceChildren();
    try {
      const result = await this.editor.api.label(this.editor.seq, this.editor.frame, box, this.maskSource);
      if (!result.in_fov) {
        this.crop.textContent = 'This box is outside the camera view.';
        return;
      }
      const img = document.createElement('img');
      img.src = result.crop_url;
      img.alt = 'object from image';
      this.crop.replaceChildren(img);
      this.showCameraLabel(box.id, result);
    } catch (error) {
      this.explain(this.crop, error, 'Object from image');
    }
  }

  // What the camera says the box is, and a button to take it.
  showCameraLabel(boxId, result) {
    if (!result.label) {
      const tried = result.classifier_top ? `; the classifier saw ${result.classifier_top[0].class_name}` : '';
      this.cameraLabel.textContent = `The camera gives no class for this box${tried}.`;
      return;
    }
    const how = result.source === 'classifier'
      ? `${SOURCE_NAMES.classifier} (${result.class_name}, ${Math.round(result.score * 100)} %)`
      : `${SOURCE_NAMES[result.source]} (${Math.round(result.score * 100)} % of ${result.votes} points)`;
    const text = document.createElement('span');
    text.textContent = `Camera: ${result.label}, from ${how} `;
    this.cameraLabel.replaceChildren(text);
    const box = this.editor.boxes.find((b) => b.id === boxId);
    if (box && box.label !== result.label) {
      const use = document.createElement('button');
      use.className = 'use-camera-label';
      use.textContent = `Use ${result.label}`;
      use.addEventListener('click', () => {
        this.editor.execute(new SetBoxCommand(this.editor, boxId, { label: result.label }));
        use.remove();
      });
      this.cameraLabel.append(use);
    }
  }
}
