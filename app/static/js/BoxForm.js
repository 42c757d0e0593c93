// Numeric fields for the selected box: centre, size, yaw (degrees).

import { SetBoxCommand } from './commands/SetBoxCommand.js';

const FIELDS = [
  ['cx', (b) => b.center[0]], ['cy', (b) => b.center[1]], ['cz', (b) => b.center[2]],
  ['l', (b) => b.size[0]], ['w', (b) => b.size[1]], ['h', (b) => b.size[2]],
  ['yaw', (b) => (b.yaw * 180) / Math.PI],
];

export class BoxForm {
  constructor(form, editor) {
    this.form = form;
    this.editor = editor;
    for (const [name] of FIELDS) {
      form.elements[name].addEventListener('change', () => this.apply());
    }
    editor.addEventListener('selectionChanged', () => this.render());
    editor.addEventListener('boxesChanged', () => this.render());
  }

  render() {
    const box = this.editor.selected;
    this.form.disabled = !box;
    for (const [name, get] of FIELDS) {
      const input = this.form.elements[name];
      input.disabled = !box;
      if (document.activeElement !== input) input.value = box ? get(box).toFixed(name === 'yaw' ? 1 : 2) : '';
    }
  }

  apply() {
    const box = this.editor.selected;
    if (!box) return;
    const v = (name) => Number(this.form.elements[name].value);
    const values = FIELDS.map(([name]) => v(name));
    if (values.some((x) => !Number.isFinite(x)) || v('l') <= 0 || v('w') <= 0 || v('h') <= 0) {
      this.render(); // refuse: sizes must be positive, every field a number
      return;
    }
    const yaw = Math.atan2(Math.sin((v('yaw') * Math.PI) / 180), Math.cos((v('yaw') * Math.PI) / 180));
    this.editor.execute(new SetBoxCommand(this.editor, box.id, {
      center: [v('cx'), v('cy'), v('cz')], size: [v('l'), v('w'), v('h')], yaw,
    }));
  }
}
