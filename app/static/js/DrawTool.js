// The draw tool: a box by hand where one-click cannot help.  Drag a rectangle on the ground
// (the 3D view, or the top side view); its sides follow the view's "up" direction, the
// longer one is the length and the heading points the way it was dragged.  A click without
// a drag takes the class's prior footprint there.  The server stands the box on the ground
// model with the class's height; adding it is one undoable step.

import { AddBoxCommand } from './commands/AddBoxCommand.js';

const MIN_DRAG = 0.3; // m: shorter sides mean a click, not a rectangle

// A footprint from corner `a` dragged to `b` ([x, y]), sides along `up` and across it.
export function footprint(a, b, up) {
  const across = [up[1], -up[0]];
  const d = [b[0] - a[0], b[1] - a[1]];
  const along = d[0] * up[0] + d[1] * up[1];
  const side = d[0] * across[0] + d[1] * across[1];
  const center = [a[0] + d[0] / 2, a[1] + d[1] / 2];
  const corners = [a, [a[0] + along * up[0], a[1] + along * up[1]], b,
    [a[0] + side * across[0], a[1] + side * across[1]]];
  if (Math.max(Math.abs(along), Math.abs(side)) < MIN_DRAG) {
    return { center: a, size: null, yaw: Math.atan2(up[1], up[0]), corners: null };
  }
  const [axis, length, width, sign] = Math.abs(along) >= Math.abs(side)
    ? [up, Math.abs(along), Math.abs(side), Math.sign(along) || 1]
    : [across, Math.abs(side), Math.abs(along), Math.sign(side) || 1];
  const yaw = Math.atan2(sign * axis[1], sign * axis[0]);
  return { center, size: [length, Math.max(width, 0.1)], yaw, corners };
}

export class DrawTool extends EventTarget {
  constructor(editor, viewer, button, classSelect) {
    super();
    this.editor = editor;
    this.viewer = viewer;
    this.button = button;
    this.classSelect = classSelect;
    this.active = false;
    this.start = null;
    button.addEventListener('click', () => this.toggle());
    viewer.addEventListener('drawstart', (e) => this.begin([e.detail.at.x, e.detail.at.y], [e.detail.up.x, e.detail.up.y]));
    viewer.addEventListener('drawmove', (e) => this.update([e.detail.at.x, e.detail.at.y]));
    viewer.addEventListener('drawend', (e) => this.finish(e.detail.at ? [e.detail.at.x, e.detail.at.y] : null));
  }

  setClasses(priors) {
    const current = this.classSelect.value || 'Car';
    this.classSelect.replaceChildren(...Object.keys(priors).map((c) => new Option(c, c)));
    this.classSelect.value = current in priors ? current : Object.keys(priors)[0];
  }

  get label() { return this.classSelect.value; }

  toggle(on = !this.active) {
    this.active = on;
    this.viewer.drawing = on;
    this.button.setAttribute('aria-pressed', String(on));
    this.start = null;
    this.viewer.setDrawPreview(null);
    this.emit('changed', { active: on });
  }

  emit(type, detail) { this.dispatchEvent(new CustomEvent(type, { detail })); }

  begin(at, up) {
    if (!this.active) return;
    this.start = { at, up, last: at };
  }

  update(at) {
    if (!this.start) return;
    this.start.last = at;
    this.viewer.setDrawPreview(footprint(this.start.at, at, this.start.up).corners);
  }

  async finish(at) {
    if (!this.start) return;
    const { at: from, up, last } = this.start;
    const shape = footprint(from, at ?? last, up);
    this.toggle(false);
    await this.place({ center: shape.center, size: shape.size, yaw: shape.yaw, label: this.label });
  }

  // Ask the server for the box standing on the ground, then add it (one undo step).
  async place(footprintBody) {
    const { editor } = this;
    try {
      const { box } = await editor.api.place(editor.seq, editor.frame, footprintBody);
      editor.execute(new AddBoxCommand(editor, box));
      this.emit('placed', { box });
    } catch (error) {
      this.emit('failed', { error });
    }
  }
}
