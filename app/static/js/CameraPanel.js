// The camera images with the frame's boxes projected on them, and the two fusion panels.  A frame
// has one camera or several (KITTI's image_02 and image_03, SUSTechPOINTS' front, left, right): the
// panel shows one large, the others in a strip; a click on a projected box selects it.

import { ApiError } from './api.js';
import { boxAt, drawBoxes } from './ProjectedBoxes.js';
import { SetBoxCommand } from './commands/SetBoxCommand.js';

const SOURCE_NAMES = { masks: 'the masks file', maskrcnn: 'Mask R-CNN', classifier: 'the crop classifier' };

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
    this.pick = element.querySelector('select.camera-pick');
    this.strip = element.querySelector('.camera-strip');
    this.enlargeButton = element.querySelector('button.enlarge');
    this.fusionButtons = [...element.querySelectorAll('button.show-masks, button.show-crop')];
    this.current = null; // the camera shown large, by name (null: the frame's only, unnamed, image)
    this.hits = [];
    this.image.addEventListener('load', () => { this.hasImage(true); this.draw(); });
    this.image.addEventListener('error', () => {
      // Nothing of the image stays on the page: no empty canvas over the buttons below.
      this.hasImage(false);
      this.message.textContent = `This frame has no camera image${this.current ? ` from ${this.current}` : ''}.`;
    });
    this.overlay.addEventListener('click', (event) => this.click(event));
    this.pick.addEventListener('change', () => this.show(this.pick.value));
    this.enlargeButton.addEventListener('click', () => this.enlarge());
    window.addEventListener('resize', () => { if (this.enlarged) this.fitEnlarged(); });
    editor.addEventListener('frameLoaded', () => this.load());
    editor.addEventListener('boxesChanged', () => this.draw());
    editor.addEventListener('selectionChanged', () => this.draw());
    element.querySelector('button.show-masks').addEventListener('click', () => this.showMasks());
    element.querySelector('button.show-crop').addEventListener('click', () => this.showCrop());
    this.source.addEventListener('change', () => { if (this.masks.firstChild) this.showMasks(); });
  }

  get maskSource() { return this.source.value; }

  // The frame's cameras, [{name, calibration}] (the server's; one unnamed where it lists none).
  get cameras() {
    const { calibration } = this.editor;
    if (calibration?.cameras?.length) return calibration.cameras;
    return [{ name: null, calibration }];
  }

  get calibration() {
    return this.cameras.find((c) => c.name === this.current)?.calibration ?? null;
  }

  // What the requests name: nothing for the frame's first camera (its image and fusion as ever).
  cameraParam(name = this.current) {
    return name === this.cameras[0].name ? null : name;
  }

  get enlarged() { return this.wrap.classList.contains('enlarged'); }

  hasImage(yes) {
    this.wrap.classList.toggle('no-image', !yes);
    this.enlargeButton.disabled = !yes;
    if (!yes && this.enlarged) this.enlarge(false);
  }

  load() {
    // A frame the server lists no camera for has no image: the camera's buttons cannot help there.
    const none = Boolean(this.editor.calibration) && !this.editor.calibration.cameras?.length;
    for (const button of this.fusionButtons) {
      button.disabled = none;
      button.title = none ? 'this frame has no camera image' : '';
    }
    const names = this.cameras.map((c) => c.name);
    if (!names.includes(this.current)) this.current = names[0]; // the camera picked stays, where this frame has it
    this.pick.replaceChildren(...names.map((name) => new Option(name, name)));
    this.pick.hidden = names.length < 2;
    this.pick.value = this.current ?? '';
    this.show(this.current, true);
  }

  // Show camera `name` large (the others in the strip); the fusion panels start over for it.
  show(name, force = false) {
    if (name === this.current && !force) return;
    this.current = name;
    this.pick.value = name ?? '';
    this.message.textContent = '';
    this.masks.textContent = '';
    this.crop.textContent = '';
    this.cameraLabel.replaceChildren();
    this.image.src = this.editor.api.imageUrl(this.editor.seq, this.editor.frame, this.cameraParam(name));
    this.renderStrip();
  }

  renderStrip() {
    const others = this.cameras.filter((c) => c.name !== this.current);
    this.strip.hidden = others.length === 0;
    this.thumbs = others.map((camera) => {
      const button = document.createElement('button');
      button.className = 'thumb';
      button.dataset.camera = camera.name;
      button.title = `show camera ${camera.name} large`;
      const img = document.createElement('img');
      const canvas = document.createElement('canvas');
      const name = document.createElement('span');
      name.textContent = camera.name;
      img.alt = `camera ${camera.name}`;
      img.addEventListener('load', () => this.drawThumb(thumb));
      img.addEventListener('error', () => button.classList.add('no-image'));
      img.src = this.editor.api.imageUrl(this.editor.seq, this.editor.frame, this.cameraParam(camera.name));
      button.append(img, canvas, name);
      button.addEventListener('click', () => this.show(camera.name));
      const thumb = { camera, img, canvas };
      return { button, thumb };
    });
    this.strip.replaceChildren(...this.thumbs.map((t) => t.button));
  }

  drawThumb({ camera, img, canvas }) {
    if (!img.naturalWidth || !camera.calibration) return;
    const scale = Math.min(1, 320 / img.naturalWidth);
    canvas.width = Math.round(img.naturalWidth * scale);
    canvas.height = Math.round(img.naturalHeight * scale);
    const ctx = canvas.getContext('2d');
    drawBoxes(ctx, camera.calibration, this.editor.boxes, this.editor.selectedId, { scale, captions: false });
  }

  draw() {
    for (const { thumb } of this.thumbs ?? []) this.drawThumb(thumb);
    if (!this.image.naturalWidth) return;
    this.overlay.width = this.image.naturalWidth;
    this.overlay.height = this.image.naturalHeight;
    const ctx = this.overlay.getContext('2d');
    ctx.clearRect(0, 0, this.overlay.width, this.overlay.height);
    const { calibration } = this;
    this.hits = [];
    if (!calibration) {
      this.message.textContent = 'No calibration for this camera: boxes cannot be drawn on the image.';
      return;
    }
    this.hits = drawBoxes(ctx, calibration, this.editor.boxes, this.editor.selectedId);
  }

  // A click on the image selects the box drawn there (the nearest the camera where several are).
  click(event) {
    const rect = this.overlay.getBoundingClientRect();
    if (!rect.width || !this.image.naturalWidth) return;
    const x = ((event.clientX - rect.left) * this.image.naturalWidth) / rect.width;
    const y = ((event.clientY - rect.top) * this.image.naturalHeight) / rect.height;
    const id = boxAt(this.hits, x, y);
    if (id !== null) this.editor.select(id);
  }

  // Show the image large over the 3D view (K; Escape or K again shrinks it back).
  enlarge(on = !this.enlarged) {
    if (on && !this.image.naturalWidth) return;
    this.wrap.classList.toggle('enlarged', on);
    this.enlargeButton.setAttribute('aria-pressed', String(on));
    this.enlargeButton.textContent = on ? 'shrink' : 'enlarge';
    if (on) this.fitEnlarged();
    else this.wrap.style.width = '';
  }

  fitEnlarged() {
    const aspect = this.image.naturalWidth / this.image.naturalHeight;
    this.wrap.style.width = `${Math.floor(Math.min(window.innerWidth * 0.96, window.innerHeight * 0.8 * aspect))}px`;
  }

  // One short line that says what to do; the server's whole reason behind a disclosure.
  explain(target, error, what) {
    const line = document.createElement('p');
    line.className = 'notice';
    if (error instanceof ApiError && error.status === 503 && this.cameraParam() && this.maskSource === 'masks') {
      line.textContent = `A masks file is the first camera's: for camera ${this.current} pick Mask R-CNN.`;
    } else if (error instanceof ApiError && error.status === 503) {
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
      const result = await this.editor.api.segmentation(this.editor.seq, this.editor.frame, this.maskSource, this.cameraParam());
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
      const result = await this.editor.api.label(this.editor.seq, this.editor.frame, box, this.maskSource, this.cameraParam());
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
