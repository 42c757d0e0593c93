// The object table's triage: its rows sorted by any column, filtered by range, and a selection of
// several rows (Ctrl+click one more, Shift+click a run of them) that is deleted, relabelled or
// verified as one undo step.  The editor's own selection stays the one box the views show.

import { RemoveBoxesCommand } from './commands/RemoveBoxesCommand.js';
import { SetBoxesCommand } from './commands/SetBoxesCommand.js';

export const range = (box) => Math.hypot(box.center[0], box.center[1]);
export const score = (box) => (typeof box.attributes?.score === 'number' ? box.attributes.score : null);

const KEYS = {
  id: (b) => b.id,
  track: (b) => b.track_id ?? Infinity,
  label: (b) => b.label ?? '',
  source: (b) => b.source,
  range,
  score: (b) => score(b) ?? Infinity,
  verified: (b) => (b.verified ? 1 : 0),
};

export class ObjectTriage {
  // element: #objects; onChange(): the table renders again.
  constructor(element, editor, onChange) {
    Object.assign(this, { element, editor, onChange });
    this.sort = null; // {key, direction 1 | -1}; null: the frame's own order
    this.marked = new Set();
    this.anchor = null; // the row a Shift+click runs from
    this.min = element.querySelector('.range-min');
    this.max = element.querySelector('.range-max');
    for (const input of [this.min, this.max]) input.addEventListener('input', () => this.onChange());
    for (const th of element.querySelectorAll('thead th[data-sort]')) {
      th.addEventListener('click', () => this.sortBy(th.dataset.sort));
    }
    const bar = element.querySelector('.marked-row');
    this.bar = bar;
    this.relabel = bar.querySelector('.marked-label');
    bar.querySelector('.marked-delete').addEventListener('click', () => this.removeMarked());
    bar.querySelector('.marked-verify').addEventListener('click', () => this.change({ verified: true }, 'Verify'));
    element.querySelector('.marked-all').addEventListener('click', () => this.markAll());
    bar.querySelector('.marked-clear').addEventListener('click', () => this.clear());
    this.relabel.addEventListener('change', () => {
      if (this.relabel.value) this.change({ label: this.relabel.value }, `Relabel as ${this.relabel.value}`);
      this.relabel.value = '';
      this.relabel.blur();
    });
    editor.addEventListener('frameLoaded', () => this.clear());
  }

  setClasses(classes) {
    this.relabel.replaceChildren(new Option('class…', ''), ...classes.map((c) => new Option(c, c)));
  }

  sortBy(key) {
    if (this.sort?.key !== key) this.sort = { key, direction: 1 };
    else if (this.sort.direction === 1) this.sort = { key, direction: -1 };
    else this.sort = null; // a third click: the frame's own order again
    for (const th of this.element.querySelectorAll('thead th[data-sort]')) {
      th.dataset.sorted = th.dataset.sort === this.sort?.key ? (this.sort.direction > 0 ? 'up' : 'down') : '';
    }
    this.onChange();
  }

  // The boxes as the table lists them: sorted, and whether each passes the range filter.
  order(boxes) {
    if (!this.sort) return boxes;
    const key = KEYS[this.sort.key];
    const { direction } = this.sort;
    return [...boxes].sort((a, b) => {
      const ka = key(a);
      const kb = key(b);
      return (ka < kb ? -1 : ka > kb ? 1 : 0) * direction;
    });
  }

  shown(box) {
    const r = range(box);
    const min = parseFloat(this.min.value);
    const max = parseFloat(this.max.value);
    return !(Number.isFinite(min) && r < min) && !(Number.isFinite(max) && r > max);
  }

  // A row clicked with Ctrl (one more or one less) or Shift (the run from the last one); true where
  // the click was a selection's, not a plain one.
  click(id, event, listed) {
    if (event.ctrlKey || event.metaKey) {
      const selected = this.editor.selectedId;
      if (!this.marked.size && selected && selected !== id) this.marked.add(selected); // the box shown is one of them
      if (this.marked.has(id)) this.marked.delete(id);
      else this.marked.add(id);
    } else if (event.shiftKey) {
      const from = listed.indexOf(this.anchor ?? this.editor.selectedId ?? id);
      const to = listed.indexOf(id);
      const [a, b] = from < 0 ? [to, to] : [Math.min(from, to), Math.max(from, to)];
      for (const other of listed.slice(a, b + 1)) this.marked.add(other);
    } else {
      this.marked.clear();
      this.anchor = id;
      this.onChange();
      return false;
    }
    this.anchor = id;
    this.onChange();
    return true;
  }

  // The boxes a rectangle in the view holds become the selection.
  markOnly(ids) {
    this.marked = new Set(ids);
    this.onChange();
  }

  markAll() {
    for (const tr of this.element.querySelectorAll('tbody tr')) if (!tr.hidden) this.marked.add(tr.dataset.boxId);
    this.onChange();
  }

  clear() {
    if (!this.marked.size) return;
    this.marked.clear();
    this.onChange();
  }

  // Shown above the table while rows are marked.
  update() {
    for (const id of [...this.marked]) if (!this.editor.box(id)) this.marked.delete(id);
    this.bar.hidden = this.marked.size === 0;
    this.bar.querySelector('.n').textContent = `${this.marked.size} selected`;
  }

  removeMarked() {
    if (!this.marked.size) return false;
    this.editor.execute(new RemoveBoxesCommand(this.editor, [...this.marked]));
    this.marked.clear();
    this.onChange();
    return true;
  }

  change(changes, name) {
    const { editor, marked } = this;
    if (!marked.size) return;
    const boxes = editor.boxes.map((b) => (marked.has(b.id) ? { ...b, ...changes } : b));
    editor.execute(new SetBoxesCommand(editor, boxes, `${name} ${marked.size} boxes`));
  }
}
