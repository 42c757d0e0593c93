// Point-wise labels in the 3D view.  `L` (or "paint") turns the brush on: the points are coloured by
// their label (the first pass from the boxes and the ground, with the painted points over it; or by
// instance), a left drag paints the class picked under the brush (the front surface only; Shift:
// through it), Ctrl+drag draws a lasso that paints every point inside it, Alt+click fills one-click's
// cluster under the pointer, "erase" gives points back to the first pass, "dim labelled" shows what is
// left.  Each stroke is one undo step; the painted points save with the frame.  The world controller
// (WorldLabelController.js) points the brush at the aggregated stretch instead (`useTarget`).

import { ApiError } from '../api.js';
import { PaintCommand } from '../commands/PaintCommand.js';
import { instanceColour } from '../Viewer.js';

const DEPTH_SLACK = 0.6; // m behind the nearest point under the brush that is still its surface
const ERASE = 'erase';
const THINGS_BELOW = 40;
const TYPE_MS = 1000; // digits typed closer together than this are one class id // SemanticKITTI's ids under 40 are things (cars, people...): a filled cluster is one instance

// Whether (x, y) lies inside the polygon [[x, y], ...] (even-odd rule).
function inside(polygon, x, y) {
  let yes = false;
  for (let i = 0, j = polygon.length - 1; i < polygon.length; j = i, i += 1) {
    const [xi, yi] = polygon[i];
    const [xj, yj] = polygon[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) yes = !yes;
  }
  return yes;
}

export class PointLabelController {
  constructor({ editor, viewer, api, status, element }) {
    Object.assign(this, { editor, viewer, api, status, element });
    this.button = element.querySelector('button.paint');
    this.picker = element.querySelector('select.paint-class');
    this.brush = element.querySelector('input.brush');
    this.summary = element.querySelector('.summary');
    this.colourBy = element.querySelector('select.label-colour');
    this.dim = element.querySelector('input.dim-labelled');
    this.lassoLine = viewer.container.querySelector('svg.lasso polyline');
    for (const control of [this.colourBy, this.dim]) control.addEventListener('change', () => this.recolour());
    this.labels = null; // id -> {name, colour: [r, g, b] 0-1}
    this.firstPass = null;
    this.stroke = null;
    this.target = editor; // what is painted: the frame (the editor), or the aggregated world
    this.button.addEventListener('click', () => this.toggle());
    viewer.addEventListener('paintstart', (e) => this.start(e.detail));
    viewer.addEventListener('paintmove', (e) => this.dab(e.detail));
    viewer.addEventListener('paintend', () => this.end());
    editor.addEventListener('frameLoaded', () => { this.firstPass = null; if (this.active) this.refresh(); });
    editor.addEventListener('boxesChanged', () => { if (this.active && !this.onWorld) this.refreshSoon(); });
    editor.addEventListener('pointLabelsChanged', (e) => { if (this.firstPass) this.recolourSome(e.detail.indices); });
  }

  get active() { return this.viewer.painting; }

  get onWorld() { return this.target !== this.editor; }

  // Paint `target` ({painted: Map, setPainted(changes)}) whose points have the first pass `firstPass`
  // ({semantic, instance}); the editor (the frame shown) again with `useTarget(editor)`.
  useTarget(target, firstPass = null) {
    this.target = target;
    this.firstPass = firstPass;
    if (firstPass) this.recolour();
  }

  // The recording's label set (SemanticKITTI's unless its settings name another): the colours and the menu.
  useLabelSet(set) {
    const key = JSON.stringify(set);
    if (key === this.setKey) return;
    this.setKey = key;
    this.labels = new Map(set.labels.map((l) => [l.id, { name: l.name, colour: l.colour.map((c) => c / 255) }]));
    const picked = this.picker.value;
    this.picker.replaceChildren(...set.paint.filter((id) => id !== 0).map((id) => new Option(`${id} ${this.labels.get(id).name}`, String(id))),
      new Option('erase (back to the boxes\' labels)', ERASE));
    if ([...this.picker.options].some((o) => o.value === picked)) this.picker.value = picked;
  }

  async toggle(on = !this.active) {
    if (!on && this.onWorld && this.leaveWorld && !(await this.leaveWorld())) return; // the world unsaved: stay
    if (on) {
      try {
        await this.refresh();
      } catch (error) {
        this.status(`Point labels unavailable: ${error.message}`, 'error');
        return;
      }
      this.before = this.viewer.colourMode;
      this.viewer.painting = true;
      this.viewer.setColourMode('labels');
      this.status('Painting point labels: drag to paint, Shift+drag through, Ctrl+drag a lasso, Alt+click fills a cluster; L stops.');
    } else {
      this.viewer.painting = false;
      if (this.viewer.colourMode === 'labels') this.viewer.setColourMode(this.before ?? 'height');
      this.status('Point labels: the brush is off (L paints again; drag orbits the view).');
    }
    this.button.setAttribute('aria-pressed', String(this.active));
    this.element.classList.toggle('painting', this.active);
  }

  async refresh() {
    const { editor } = this;
    if (this.onWorld) return;
    const seq = editor.seq;
    const frame = editor.frame;
    const answer = await this.api.pointLabels(seq, frame, editor.boxes);
    if (editor.seq !== seq || editor.frame !== frame) return;
    this.useLabelSet(answer.labelSet);
    this.firstPass = answer.firstPass;
    if (editor.painted === null) editor.painted = answer.painted; // the saved ones: nothing changed yet
    this.recolour();
  }

  refreshSoon() {
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.refresh().catch(() => {}), 250);
  }

  label(k) {
    const painted = this.target.painted?.get(k);
    return painted ? painted[0] : this.firstPass.semantic[k];
  }

  recolour() {
    const n = this.viewer.count;
    if (!this.firstPass || this.firstPass.semantic.length !== n) return;
    const colours = this.viewer.labelColours?.length === 3 * n ? this.viewer.labelColours : new Float32Array(3 * n);
    const counts = new Map();
    const look = this.look();
    for (let k = 0; k < n; k += 1) {
      const id = this.paint(k, colours, look);
      counts.set(id, (counts.get(id) ?? 0) + 1);
    }
    this.viewer.labelColours = colours;
    if (this.viewer.colourMode === 'labels') this.viewer.recolour();
    const painted = this.target.painted?.size ?? 0;
    this.unlabelled = counts.get(0) ?? 0;
    this.summary.textContent = `${painted.toLocaleString('en')} painted · ${this.unlabelled.toLocaleString('en')} unlabelled`;
  }

  // How the points are coloured now: by instance or class, the labelled ones dimmed or not.
  look() { return { byInstance: this.colourBy.value === 'instance', dim: this.dim.checked }; }

  // Point k's colour into colours (N x 3) as `look` says; returns its label.
  paint(k, colours, { byInstance, dim }) {
    const id = this.label(k);
    let c = id === 0 ? [0.45, 0.45, 0.45] : (this.labels.get(id)?.colour ?? [1, 1, 1]);
    if (byInstance) {
      const instance = this.target.painted?.get(k)?.[1] ?? this.firstPass.instance[k];
      c = instance === 0 ? [0.35, 0.35, 0.35] : instanceColour(instance);
    }
    const f = dim && id !== 0 ? 0.15 : 1; // dimmed: the points still unlabelled stand out
    colours[3 * k] = c[0] * f; colours[3 * k + 1] = c[1] * f; colours[3 * k + 2] = c[2] * f;
    return id;
  }

  // The points a stroke changed only (the whole cloud when the colours are not made yet).
  recolourSome(indices) {
    const colours = this.viewer.labelColours;
    if (!indices || !colours || colours.length !== 3 * this.viewer.count) { this.recolour(); return; }
    const look = this.look();
    for (const k of indices) this.paint(k, colours, look);
    this.viewer.recolourPoints(indices);
    this.summary.textContent = `${(this.target.painted?.size ?? 0).toLocaleString('en')} painted`
      + (this.unlabelled === undefined ? '' : ` · ${this.unlabelled.toLocaleString('en')} unlabelled before this stroke`);
  }

  // A digit typed while painting: the digits typed within TYPE_MS make a class id, picked as soon as
  // the menu has it ("4", "0": road); a digit that starts no id begins again.
  typeClass(digit) {
    const now = performance.now();
    const ids = [...this.picker.options].map((o) => o.value);
    let typed = (now - (this.typedAt ?? -Infinity) < TYPE_MS ? this.typed ?? '' : '') + digit;
    if (!ids.some((id) => id.startsWith(typed))) typed = digit;
    this.typed = typed;
    this.typedAt = now;
    if (ids.includes(typed)) {
      this.picker.value = typed;
      this.status(`Painting ${this.picker.selectedOptions[0].textContent}.`);
    }
    return true;
  }

  value(instance = 0) {
    return this.picker.value === ERASE ? null : [Number(this.picker.value), instance];
  }

  start(detail) {
    if (!this.firstPass) return;
    if (detail.fill) { this.fill(detail); return; }
    this.stroke = { changes: new Map(), screen: this.viewer.screenPoints(), lasso: detail.lasso ? [] : null };
    this.dab(detail);
  }

  // The lasso so far, drawn over the view (client pixels, relative to the view).
  drawLasso(points) {
    const rect = this.viewer.container.getBoundingClientRect();
    this.lassoLine.setAttribute('points', points.map(([x, y]) => `${x - rect.left},${y - rect.top}`).join(' '));
  }

  // Every point inside the lasso (through: a lasso is drawn around what it takes).
  closeLasso(polygon) {
    this.drawLasso([]);
    const stroke = this.stroke;
    if (polygon.length < 3) return;
    const { x, y, w } = stroke.screen;
    const hidden = !this.viewer.showGround && this.viewer.ground;
    const value = this.value();
    for (let k = 0; k < w.length; k += 1) {
      if (w[k] <= 0 || (hidden && hidden[k]) || !inside(polygon, x[k], y[k])) continue;
      stroke.changes.set(k, [this.target.painted?.get(k) ?? null, value]);
    }
    if (stroke.changes.size) this.target.setPainted(new Map([...stroke.changes].map(([k, [, after]]) => [k, after])));
  }

  // The points under the brush: within its radius on screen, and (unless through) no deeper than the
  // nearest of them by DEPTH_SLACK: the surface in front, not the road behind a car.
  dab({ clientX, clientY, through }) {
    const stroke = this.stroke;
    if (!stroke) return;
    if (stroke.lasso) { stroke.lasso.push([clientX, clientY]); this.drawLasso(stroke.lasso); return; }
    const { x, y, w } = stroke.screen;
    const r = Number(this.brush.value);
    const hidden = !this.viewer.showGround && this.viewer.ground;
    const under = [];
    let nearest = Infinity;
    for (let k = 0; k < w.length; k += 1) {
      if (w[k] <= 0 || (hidden && hidden[k])) continue;
      const dx = x[k] - clientX;
      const dy = y[k] - clientY;
      if (dx * dx + dy * dy > r * r) continue;
      under.push(k);
      if (w[k] < nearest) nearest = w[k];
    }
    const value = this.value();
    const now = new Map();
    for (const k of under) {
      if (!through && w[k] > nearest + DEPTH_SLACK) continue;
      const before = stroke.changes.has(k) ? stroke.changes.get(k)[0] : (this.target.painted?.get(k) ?? null);
      stroke.changes.set(k, [before, value]);
      now.set(k, value);
    }
    if (now.size) this.target.setPainted(now);
  }

  end() {
    const stroke = this.stroke;
    if (stroke?.lasso) this.closeLasso(stroke.lasso);
    this.stroke = null;
    if (stroke && stroke.changes.size) this.editor.execute(new PaintCommand(this.target, stroke.changes));
    this.recolour(); // the counts again, once a stroke
  }

  // Alt+click: the cluster one-click finds under the pointer, every point of it, as one instance of a thing.
  async fill({ clientX, clientY }) {
    if (this.onWorld) { this.status('Fill works on one scan: W goes back to it.', 'warn'); return; }
    const picked = this.viewer.pickPoint(clientX, clientY);
    if (!picked) { this.status('Fill: no point under the pointer.', 'warn'); return; }
    let answer;
    try {
      answer = await this.api.oneclick(this.editor.seq, this.editor.frame, picked.point, [], null, true);
    } catch (error) {
      const why = error instanceof ApiError && error.status === 422 ? `no cluster there (${error.message})` : error.message;
      this.status(`Fill: ${why}.`, 'warn');
      return;
    }
    let instance = 0;
    if (this.picker.value !== ERASE && Number(this.picker.value) < THINGS_BELOW) {
      let most = 0;
      for (const id of this.firstPass.instance) if (id > most) most = id;
      for (const [, id] of this.target.painted?.values() ?? []) if (id > most) most = id;
      instance = most + 1;
    }
    const value = this.value(instance);
    const changes = new Map();
    for (const k of answer.point_indices) changes.set(k, [this.target.painted?.get(k) ?? null, value]);
    this.editor.execute(new PaintCommand(this.target, changes));
    this.status(`Filled ${changes.size} points of the cluster${value ? ` as ${this.labels.get(value[0]).name}` : ' (erased)'}.`);
  }
}
