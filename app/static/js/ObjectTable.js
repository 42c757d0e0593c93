// The object table: id, track, label (editable), source, verified; a row selects its box.
// "accept all" verifies every box of the frame in one undoable step.

import { SetBoxCommand } from './commands/SetBoxCommand.js';
import { SetBoxesCommand } from './commands/SetBoxesCommand.js';

const SOURCE_TITLES = {
  oneclick: 'one-click', fusion: 'one-click, class from the camera', tracked: 'tracked from another frame',
  manual: 'drawn by hand', imported: 'imported labels',
};

export class ObjectTable {
  constructor(element, editor, viewer) {
    this.element = element;
    this.editor = editor;
    this.viewer = viewer;
    editor.addEventListener('boxesChanged', () => this.render());
    editor.addEventListener('selectionChanged', () => this.highlight());
  }

  // Mark every box verified: one step; says how many changed (0: nothing to do, no step).
  acceptAll() {
    const { editor } = this;
    const changed = editor.boxes.filter((b) => !b.verified).length;
    if (changed) {
      editor.execute(new SetBoxesCommand(editor, editor.boxes.map((b) => ({ ...b, verified: true })), 'Accept all'));
    }
    return changed;
  }

  // V: the selected box verified or not (one step).
  toggleVerified() {
    const box = this.editor.selected;
    if (box) this.editor.execute(new SetBoxCommand(this.editor, box.id, { verified: !box.verified }));
    return box;
  }

  render() {
    const body = this.element.querySelector('tbody');
    body.replaceChildren(...this.editor.boxes.map((box) => this.row(box)));
    this.element.querySelector('.count').textContent = `${this.editor.boxes.length} objects`;
    this.highlight();
  }

  row(box) {
    const tr = document.createElement('tr');
    tr.dataset.boxId = box.id;
    const label = document.createElement('select');
    label.className = 'label';
    label.append(new Option('(none)', ''), ...this.editor.classes.map((c) => new Option(c, c)));
    if (box.attributes?.proposal === 'size') label.title = 'proposed from the box size: check it';
    label.value = box.label ?? '';
    label.addEventListener('change', () => {
      this.editor.execute(new SetBoxCommand(this.editor, box.id, { label: label.value || null }));
    });
    const verified = document.createElement('input');
    verified.type = 'checkbox';
    verified.className = 'verified';
    verified.checked = box.verified;
    verified.addEventListener('change', () => {
      this.editor.execute(new SetBoxCommand(this.editor, box.id, { verified: verified.checked }));
    });
    verified.title = 'verified (V)';
    const cells = [[box.id.slice(0, 6), box.id], [box.track_id ?? '', `track ${box.track_id ?? '(none)'}`], [label, null],
      [box.source, SOURCE_TITLES[box.source] ?? box.source], [verified, null]];
    for (const [content, title] of cells) {
      const td = document.createElement('td');
      td.append(content);
      if (title) td.title = title;
      tr.append(td);
    }
    if (box.source === 'tracked' && !box.verified) tr.classList.add('unverified');
    if (box.attributes?.predicted) {
      tr.classList.add('predicted');
      tr.title = 'predicted: the object was not re-found on the points; check it';
    }
    tr.addEventListener('click', (event) => {
      if (event.target.closest('select, input')) return;
      this.editor.select(box.id);
      this.viewer.frameBox(box);
    });
    return tr;
  }

  highlight() {
    for (const tr of this.element.querySelectorAll('tbody tr')) {
      tr.classList.toggle('selected', tr.dataset.boxId === this.editor.selectedId);
    }
  }
}
