// The recording's own labels (KITTI label_2) as a read-only layer, and an action that adds
// them to the frame as boxes (one undoable step; boxes already there are not added twice).

import { SetBoxesCommand } from './commands/SetBoxesCommand.js';

export class ReferencePanel extends EventTarget {
  constructor(element, editor, viewer) {
    super();
    this.editor = editor;
    this.viewer = viewer;
    this.row = element.querySelector('.reference-row');
    this.toggle = element.querySelector('input.show-reference');
    this.toggle.checked = true;
    this.toggle.addEventListener('change', () => this.draw());
    element.querySelector('button.import-reference').addEventListener('click', () => this.importAll());
    editor.addEventListener('frameLoaded', () => this.draw());
    editor.addEventListener('referenceLoaded', () => this.draw());
  }

  draw() {
    const boxes = this.editor.reference;
    this.row.hidden = boxes.length === 0;
    this.row.querySelector('.n').textContent = String(boxes.length);
    this.viewer.setReference(boxes, this.toggle.checked);
  }

  // Returns how many boxes were added.
  importAll() {
    const { editor } = this;
    const have = new Set(editor.boxes.map((b) => b.id));
    const added = editor.reference.filter((b) => !have.has(b.id));
    if (added.length) editor.execute(new SetBoxesCommand(editor, [...editor.boxes, ...added], 'Import reference labels'));
    this.dispatchEvent(new CustomEvent('imported', { detail: { added: added.length } }));
    return added.length;
  }
}
