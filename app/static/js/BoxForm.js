// Numeric fields for the selected box: centre, size, yaw (degrees).  An edit is one command,
// committed on Enter or when the field loses focus; a bad value is said next to the fields
// and changes nothing.  Ctrl+Z / Ctrl+Shift+Z in a field act on the box, as everywhere.

import { SetBoxCommand } from './commands/SetBoxCommand.js';

const FIELDS = [
  ['cx', (b) => b.center[0]], ['cy', (b) => b.center[1]], ['cz', (b) => b.center[2]],
  ['l', (b) => b.size[0]], ['w', (b) => b.size[1]], ['h', (b) => b.size[2]],
  ['yaw', (b) => (b.yaw * 180) / Math.PI],
];
const SIZES = new Set(['l', 'w', 'h']);
const NAMES = { cx: 'x', cy: 'y', cz: 'z', l: 'length', w: 'width', h: 'height', yaw: 'yaw' };

export class BoxForm {
  constructor(form, editor, errorLine) {
    this.form = form;
    this.editor = editor;
    this.error = errorLine;
    form.addEventListener('submit', (event) => event.preventDefault()); // Enter commits a field, never submits
    for (const [name] of FIELDS) {
      const input = form.elements[name];
      input.addEventListener('change', () => this.apply(name));
      input.addEventListener('keydown', (event) => this.onKey(event, name));
    }
    editor.addEventListener('selectionChanged', () => this.render(true));
    editor.addEventListener('boxesChanged', () => this.render());
  }

  onKey(event, name) {
    const ctrl = event.ctrlKey || event.metaKey;
    if (ctrl && event.key.toLowerCase() === 'z') {
      event.preventDefault(); // not the field's own text undo: the box's
      this.editor.undoOrRedo(event.shiftKey);
      this.render(true);
    } else if (event.key === 'Escape') {
      this.render(true); // drop the text typed, keep the box
      event.target.blur(); // and the keys are the page's shortcuts again
    } else if (event.key === 'Enter') {
      event.preventDefault();
      this.apply(name);
      if (!event.target.classList.contains('invalid')) event.target.blur(); // a bad value stays to be fixed
    }
  }

  // force: rewrite every field, the focused one too (after an undo, a new selection).
  render(force = false) {
    const box = this.editor.selected;
    this.form.disabled = !box;
    if (force || !box) this.say(null);
    for (const [name, get] of FIELDS) {
      const input = this.form.elements[name];
      input.disabled = !box;
      if (force) input.classList.remove('invalid');
      if (force || document.activeElement !== input) input.value = box ? get(box).toFixed(name === 'yaw' ? 1 : 2) : '';
    }
  }

  say(message, name = null) {
    this.error.textContent = message ?? '';
    for (const [field] of FIELDS) this.form.elements[field].classList.toggle('invalid', field === name);
  }

  // Commit one field: a finite number (a positive one for sizes), else a message and no change.
  apply(name) {
    const box = this.editor.selected;
    if (!box) return;
    const text = this.form.elements[name].value.trim();
    const value = text === '' ? NaN : Number(text);
    if (!Number.isFinite(value) || (SIZES.has(name) && value <= 0)) {
      const want = SIZES.has(name) ? 'a number above 0 (metres)' : 'a number';
      this.say(`${NAMES[name]} must be ${want}, not "${text.slice(0, 12)}": the box keeps ${FIELDS.find(([f]) => f === name)[1](box).toFixed(2)}`, name);
      return;
    }
    this.say(null);
    const changes = {
      cx: () => ({ center: [value, box.center[1], box.center[2]] }),
      cy: () => ({ center: [box.center[0], value, box.center[2]] }),
      cz: () => ({ center: [box.center[0], box.center[1], value] }),
      l: () => ({ size: [value, box.size[1], box.size[2]] }),
      w: () => ({ size: [box.size[0], value, box.size[2]] }),
      h: () => ({ size: [box.size[0], box.size[1], value] }),
      yaw: () => ({ yaw: Math.atan2(Math.sin((value * Math.PI) / 180), Math.cos((value * Math.PI) / 180)) }),
    }[name]();
    const current = FIELDS.find(([f]) => f === name)[1](box);
    if (Math.abs(current - value) < 1e-9) return; // Enter then blur: one command, not two
    this.editor.execute(new SetBoxCommand(this.editor, box.id, changes));
  }
}
