// The object table: id, track, label (editable), source, verified; a row selects its box.

import { SetBoxCommand } from './commands/SetBoxCommand.js';

export const CLASSES = ['Car', 'Van', 'Truck', 'Pedestrian', 'Person_sitting', 'Cyclist', 'Tram', 'Misc'];

export class ObjectTable {
  constructor(element, editor, viewer) {
    this.element = element;
    this.editor = editor;
    this.viewer = viewer;
    editor.addEventListener('boxesChanged', () => this.render());
    editor.addEventListener('selectionChanged', () => this.highlight());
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
    label.append(new Option('(none)', ''), ...CLASSES.map((c) => new Option(c, c)));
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
    const cells = [box.id.slice(0, 8), box.track_id ?? '', label, box.source, verified];
    for (const content of cells) {
      const td = document.createElement('td');
      td.append(content);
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
