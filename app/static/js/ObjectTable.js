// The object table: id, track and label (editable), source, range, score, verified; a row selects its
// box.  "accept all" verifies every box of the frame in one undoable step; "unverified only" lists
// the boxes still to check; sorting, the range filter and a selection of several rows are the
// triage's (ObjectTriage.js).

import { RemoveBoxCommand } from './commands/RemoveBoxCommand.js';
import { SetBoxCommand } from './commands/SetBoxCommand.js';
import { SetBoxesCommand } from './commands/SetBoxesCommand.js';
import { ObjectTriage, range, score } from './ObjectTriage.js';
import { SelectRect } from './SelectRect.js';

const SOURCE_TITLES = {
  oneclick: 'one-click', fusion: 'one-click, class from the camera', tracked: 'tracked from another frame',
  manual: 'drawn by hand', imported: 'imported labels', auto: 'proposed for the whole frame',
};

// A box id short enough for a table cell and still telling boxes apart: the tail, where imported
// boxes ("<frame>-<k>") differ (their heads are all the frame's id).
export function shortId(id) {
  return id.slice(-6);
}

export class ObjectTable {
  // setTrackId(boxId, text) -> whether the typed track id was taken (TrackEditController's).
  constructor(element, editor, viewer, setTrackId = () => false) {
    this.element = element;
    this.editor = editor;
    this.viewer = viewer;
    this.setTrackId = setTrackId;
    this.filter = element.querySelector('.only-unverified');
    this.filter.addEventListener('change', () => {
      element.classList.toggle('only-unverified', this.filter.checked);
      this.render();
    });
    this.triage = new ObjectTriage(element, editor, () => this.render());
    new SelectRect(viewer, editor, (ids) => this.triage.markOnly(ids)); // eslint-disable-line no-new
    editor.addEventListener('sequencesChanged', () => this.triage.setClasses(editor.classes));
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

  // Delete: the rows selected in the table, else the box selected (one step).
  remove() {
    const { editor } = this;
    if (this.triage.removeMarked()) return;
    if (editor.selected) editor.execute(new RemoveBoxCommand(editor, editor.selectedId));
  }

  // V: the selected box verified or not (one step).
  toggleVerified() {
    const box = this.editor.selected;
    if (box) this.editor.execute(new SetBoxCommand(this.editor, box.id, { verified: !box.verified }));
    return box;
  }

  // Rows are made once per box and updated in place (a drag's many edits touch one row).
  render() {
    const body = this.element.querySelector('tbody');
    this.rows ??= new Map();
    const ids = new Set(this.editor.boxes.map((b) => b.id));
    for (const [id, tr] of this.rows) if (!ids.has(id)) { tr.remove(); this.rows.delete(id); }
    this.triage.order(this.editor.boxes).forEach((box, k) => {
      let tr = this.rows.get(box.id);
      if (!tr) { tr = this.row(box.id); this.rows.set(box.id, tr); }
      this.fill(tr, box);
      tr.hidden = !this.triage.shown(box);
      if (body.children[k] !== tr) body.insertBefore(tr, body.children[k] ?? null);
    });
    const n = this.editor.boxes.length;
    const open = this.editor.boxes.filter((b) => !b.verified).length;
    const shown = this.editor.boxes.filter((b) => this.triage.shown(b)).length;
    this.element.querySelector('.count').textContent = (this.filter.checked ? `${open} of ${n} unverified` : `${n} objects`)
      + (shown < n ? `, ${shown} in range` : '');
    this.triage.update();
    this.highlight();
  }

  row(id) {
    const tr = document.createElement('tr');
    tr.dataset.boxId = id;
    const label = document.createElement('select');
    label.className = 'label';
    label.append(new Option('(none)', ''), ...this.editor.classes.map((c) => new Option(c, c)));
    label.addEventListener('change', () => {
      this.editor.execute(new SetBoxCommand(this.editor, id, { label: label.value || null }));
      label.blur(); // the keys go back to the page: V verifies, it does not pick "Van"
    });
    const verified = document.createElement('input');
    verified.type = 'checkbox';
    verified.className = 'verified';
    verified.title = 'verified (V)';
    verified.addEventListener('change', () => {
      this.editor.execute(new SetBoxCommand(this.editor, id, { verified: verified.checked }));
    });
    const track = document.createElement('input');
    track.className = 'track';
    track.inputMode = 'numeric';
    track.title = "the box's track id: type another to make it part of that track (empty: none)";
    const commitTrack = () => {
      if (!this.setTrackId(id, track.value)) track.value = this.editor.box(id)?.track_id ?? ''; // refused: the box's
    };
    track.addEventListener('change', commitTrack);
    track.addEventListener('keydown', (event) => {
      if (event.key === 'Enter') { event.preventDefault(); track.blur(); }
      if (event.key === 'Escape') { track.value = this.editor.box(id)?.track_id ?? ''; track.blur(); }
    });
    for (const content of [shortId(id), track, label, '', '', '', verified]) {
      const td = document.createElement('td');
      td.append(content);
      tr.append(td);
    }
    tr.cells[0].title = id;
    tr.addEventListener('click', (event) => {
      if (event.target.closest('select, input')) return;
      const listed = [...tr.parentElement.children].filter((row) => !row.hidden && row.offsetParent !== null)
        .map((row) => row.dataset.boxId);
      if (this.triage.click(id, event, listed)) return;
      const box = this.editor.box(id);
      if (!box) return;
      this.editor.select(id);
      this.viewer.frameBox(box);
    });
    return tr;
  }

  fill(tr, box) {
    const [, track, labelCell, source, distance, scoreCell] = tr.cells;
    const input = track.firstChild;
    if (document.activeElement !== input) input.value = box.track_id ?? '';
    const label = labelCell.firstChild;
    if (label.value !== (box.label ?? '')) label.value = box.label ?? '';
    label.title = box.attributes?.proposal === 'size' ? 'proposed from the box size: check it' : '';
    const learned = box.attributes?.learned;
    source.textContent = learned ? `${box.source} · learned` : box.source;
    const rules = box.attributes?.rules;
    source.title = (SOURCE_TITLES[box.source] ?? box.source)
      + (rules !== undefined ? `; the rules scored it ${rules}, labelled real frames taught the rest` : '')
      + (learned
        ? `; scored ${box.attributes.score} with what this project's saves taught (${Math.round(learned * 100)} %; `
          + `without it: ${box.attributes.rule_score})` : '');
    distance.textContent = range(box).toFixed(range(box) < 100 ? 1 : 0); // 104 m, not 104.2: it fits the column
    const s = score(box);
    scoreCell.textContent = s === null ? '' : s.toFixed(2).replace(/^0\./, '.'); // .80: it fits the column
    const unsure = box.source === 'auto' && s !== null && s < this.editor.sureScore;
    scoreCell.title = unsure ? 'unsure: scored below the sure score (dim in the view); check or delete it' : '';
    tr.classList.toggle('unsure', unsure);
    tr.cells[6].firstChild.checked = box.verified;
    tr.classList.toggle('unverified', box.source === 'tracked' && !box.verified);
    tr.classList.toggle('is-verified', box.verified);
    tr.classList.toggle('predicted', Boolean(box.attributes?.predicted));
    tr.title = box.attributes?.predicted ? 'predicted: the object was not re-found on the points; check it' : '';
  }

  highlight() {
    for (const tr of this.element.querySelectorAll('tbody tr')) {
      tr.classList.toggle('selected', tr.dataset.boxId === this.editor.selectedId);
      tr.classList.toggle('marked', this.triage.marked.has(tr.dataset.boxId));
    }
  }
}
