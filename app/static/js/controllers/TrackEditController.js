// A track edited as one, from the selected box: its class in every frame, another track merged
// into it, the track split at this frame; and a box's track id typed in the object table.  Each
// is one undo step (the other frames are written by the server, see TrackEditCommand).

import { SetBoxCommand } from '../commands/SetBoxCommand.js';
import { TrackEditCommand } from '../commands/TrackEditCommand.js';

const MAX_TRACK_ID = 2 ** 53 - 1;

// A typed track id: an integer 0..2^53-1, or null for "" (no track); undefined when it is neither.
export function parseTrackId(text) {
  const value = String(text).trim();
  if (value === '') return null;
  if (!/^\d+$/.test(value)) return undefined;
  const id = Number(value);
  return id <= MAX_TRACK_ID ? id : undefined;
}

export class TrackEditController {
  constructor({ editor, api, status, element }) {
    Object.assign(this, { editor, api, status, element });
    this.label = element.querySelector('.track-class');
    this.mergeWith = element.querySelector('.merge-with');
    this.label.append(new Option('(none)', ''));
    editor.addEventListener('sequencesChanged', () => {
      if (this.label.options.length === 1) this.label.append(...editor.classes.map((c) => new Option(c, c)));
    });
    this.label.addEventListener('change', () => { this.relabel(this.label.value || null); this.label.blur(); });
    element.querySelector('.merge').addEventListener('click', () => this.merge(this.mergeWith.value));
    this.mergeWith.addEventListener('keydown', (event) => {
      if (event.key === 'Enter') { event.preventDefault(); this.merge(this.mergeWith.value); }
    });
    element.querySelector('.split').addEventListener('click', () => this.split());
    for (const type of ['selectionChanged', 'boxesChanged', 'frameLoaded']) editor.addEventListener(type, () => this.render());
  }

  get track() {
    const box = this.editor.selected;
    return box && box.track_id !== null && box.track_id !== undefined ? box.track_id : null;
  }

  render() {
    const box = this.editor.selected;
    const inRecording = this.editor.sequence?.kind === 'sequence';
    this.element.hidden = !box || this.track === null || !inRecording;
    if (this.element.hidden) return;
    this.element.querySelector('.track-id').textContent = this.track;
    if (document.activeElement !== this.label) this.label.value = box.label ?? '';
  }

  // Save this frame first: the server reads the other frames, the page holds this one.
  async ready() {
    const { editor } = this;
    if (this.track === null) { this.status('Select a box of a track.', 'warn'); return false; }
    try {
      return !editor.dirty || (await editor.save());
    } catch (error) {
      this.status(`Save failed: ${error.message}. Your edits are still here.`, 'error', 0);
      return false;
    }
  }

  async run(name, call, change, said) {
    const { editor, status } = this;
    try {
      const result = await call();
      const command = new TrackEditCommand(editor, this.api, { name, written: result.written, change: change(result), report: status });
      editor.execute(command);
      if (command.frames) await editor.loadSequences();
      status(`${said(result)}: here and in ${command.frames} other frame(s), saved there (undo undoes it everywhere).`, 'info', 8000);
    } catch (error) {
      status(`${name}: ${error.message}`, 'error', 8000);
    }
  }

  // The track's class in every frame, verified boxes too (the annotator said it).
  async relabel(label) {
    const track = this.track;
    if (!(await this.ready())) return;
    await this.run(`Class of track ${track}`,
      () => this.api.editTrack(this.editor.seq, 'relabel', { track_id: track, label, skip: this.editor.frame }),
      () => (b) => (b.track_id === track ? { ...b, label } : b),
      () => `Track ${track} is ${label ?? 'without a class'}`);
  }

  // Another track is this object too: its boxes take this track's id (refused where a frame holds both).
  async merge(text) {
    const track = this.track;
    const other = parseTrackId(text);
    if (other === undefined || other === null) { this.status(`Type the id of the track to merge into track ${track}.`, 'warn'); return; }
    if (other === track) { this.status(`That is track ${track} itself.`, 'warn'); return; }
    const here = this.editor.boxes.map((b) => b.track_id);
    if (here.includes(other) && here.includes(track)) {
      this.status(`Tracks ${track} and ${other} both have a box in this frame: one object has one box a frame, delete one first.`, 'warn');
      return;
    }
    if (!(await this.ready())) return;
    await this.run(`Merge track ${other} into ${track}`,
      () => this.api.editTrack(this.editor.seq, 'merge', { track_id: other, into: track, skip: this.editor.frame,
        skip_track_ids: here.filter((t) => t !== null && t !== undefined) }),
      () => (b) => (b.track_id === other ? { ...b, track_id: track } : b),
      () => `Track ${other} is part of track ${track} now`);
    this.mergeWith.value = '';
  }

  // The track is two objects: from this frame on its boxes are a new track.
  async split() {
    const track = this.track;
    if (!(await this.ready())) return;
    await this.run(`Split track ${track}`,
      () => this.api.editTrack(this.editor.seq, 'split', { track_id: track, at_frame: this.editor.frame, skip: this.editor.frame }),
      (result) => (b) => (b.track_id === track ? { ...b, track_id: result.track_id } : b),
      (result) => `Track ${track} ends before this frame; from here on it is track ${result.track_id}`);
  }

  // The object table's track cell: this box's track id (one undo step, saved with the frame).
  setTrackId(boxId, text) {
    const { editor, status } = this;
    const box = editor.box(boxId);
    const id = parseTrackId(text);
    if (!box) return false;
    if (id === undefined) { status(`A track id is a whole number from 0 (or empty for none), not "${String(text).slice(0, 12)}".`, 'warn'); return false; }
    if (id === box.track_id) return true;
    const twin = id !== null && editor.boxes.find((b) => b.id !== boxId && b.track_id === id);
    if (twin) { status(`Another box of this frame is track ${id}: one object has one box a frame.`, 'warn'); return false; }
    const command = new SetBoxCommand(editor, boxId, { track_id: id });
    command.name = 'Track id';
    editor.execute(command);
    return true;
  }
}
