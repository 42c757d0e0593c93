// The page's one state object: the frame shown, its points and boxes, the selection.
// Panels subscribe to its events; every change to boxes goes through a command.

import { ConflictError } from './api.js';
import { History } from './History.js';
import { applyPainted } from './commands/PaintCommand.js';

// Every event the editor sends, declared once: sending or listening for another name is a mistake
// that fails at once (a listener for a misspelt event would never run).
export const EDITOR_EVENTS = new Set(['sequencesChanged', 'loading', 'referenceLoaded', 'frameLoaded', 'boxesChanged',
  'selectionChanged', 'dirtyChanged', 'saved', 'conflict', 'historyChanged', 'pointLabelsChanged']);

function declared(type) {
  if (!EDITOR_EVENTS.has(type)) throw new Error(`the editor has no event "${type}" (its events: ${[...EDITOR_EVENTS].join(', ')})`);
  return type;
}

export class Editor extends EventTarget {
  constructor(api) {
    super();
    this.api = api;
    this.sequences = [];
    this.seq = null;
    this.frame = null;
    this.points = null; // Float32Array, N x 4
    this.ground = null; // Uint8Array, N
    this.calibration = null;
    this.classes = []; // the tool's label classes, from the server's one table
    this.sizePriors = {}; // class -> [l, w, h], for the classes that have one
    this.sureScore = 1; // the server's (GET /api/classes); until it answers, no proposal is sure
    this.clickReach = Infinity; // ...and until then every box goes with a click
    this.reference = []; // the recording's own labels of this frame (read-only)
    this.boxes = [];
    this.selectedId = null;
    this.revision = 0;
    this.deletedUnsaved = new Map(); // id -> box the annotator deleted since the last save (Delete, not undo)
    this.painted = null; // Map point index -> [semantic, instance]: the points labelled by hand (null: not read yet)
    this.paintedChanged = false; // painted since the last save: the save sends them
    this.dirty = false;
    this.conflict = null;
    this.busy = false;
    this.history = new History(this);
  }

  emit(type, detail = {}) { this.dispatchEvent(new CustomEvent(declared(type), { detail })); }

  addEventListener(type, listener, options) { super.addEventListener(declared(type), listener, options); }

  box(id) { return this.boxes.find((b) => b.id === id) || null; }
  get selected() { return this.box(this.selectedId); }
  get sequence() { return this.sequences.find((s) => s.id === this.seq) || null; }

  // guard(command): false refuses it (the world controller lets only strokes through while the world is
  // shown); execute answers whether the command ran.
  execute(command) {
    if (this.guard && !this.guard(command)) return false;
    this.history.execute(command);
    return true;
  }
  // The commands' own mutations say what changed: nothing is announced twice.
  undo() { this.history.undo(); }
  redo() { this.history.redo(); }

  // Raw mutations, called by commands only.
  insertBox(box, index = this.boxes.length) {
    this.boxes.splice(index, 0, box);
    this.markDirty();
  }

  deleteBox(id) {
    this.boxes = this.boxes.filter((b) => b.id !== id);
    if (this.selectedId === id) this.select(null);
    this.markDirty();
  }

  // A box the annotator deleted (RemoveBoxCommand): the save tells the server, which remembers its
  // place even where no saved revision held it (a proposal deleted before the frame was saved).
  noteDeleted(box, deleted = true) {
    if (deleted) this.deletedUnsaved.set(box.id, structuredClone(box));
    else this.deletedUnsaved.delete(box.id);
  }

  replaceBox(box) {
    const i = this.boxes.findIndex((b) => b.id === box.id);
    if (i >= 0) this.boxes[i] = box;
    this.markDirty();
  }

  // Paint points (PaintCommand): index -> [semantic, instance], or null to give it back to the first pass.
  setPainted(changes) {
    if (!this.painted) this.painted = new Map();
    applyPainted(this.painted, changes);
    this.paintedChanged = true;
    this.markDirty('pointLabelsChanged', { indices: [...changes.keys()] });
  }

  replaceAll(boxes) {
    this.boxes = boxes;
    if (!this.box(this.selectedId)) this.select(null);
    this.markDirty();
  }

  // One `changed` event a mutation ('boxesChanged', or 'pointLabelsChanged' for painted points);
  // 'dirtyChanged' only when the frame turns dirty.
  markDirty(changed = 'boxesChanged', detail = {}) {
    const was = this.dirty;
    this.dirty = true;
    this.emit(changed, detail);
    if (!was) this.emit('dirtyChanged');
  }

  select(id) {
    if (this.selectedId === id) return;
    this.selectedId = id;
    this.emit('selectionChanged');
  }

  async loadSequences() {
    const [listed, classes] = await Promise.all([this.api.sequences(), this.api.classes()]);
    this.sequences = listed.sequences;
    this.classes = classes.classes;
    this.sizePriors = classes.size_priors;
    this.sureScore = classes.sure_score; // a proposal scored lower is unsure (shown dim)
    this.clickReach = classes.click_reach; // m: the boxes a click can concern lie this near it
    this.classAttributes = classes.attributes ?? {}; // class -> the free flags its boxes can carry
    this.occlusionLevels = classes.occlusion_levels ?? {}; // '0'..'3' -> KITTI's names
    this.emit('sequencesChanged');
  }

  // Everything a frame shows, requested at once: [points, ground, annotation, calibration] and,
  // off the way to the first render, the reference labels (a promise of their own).
  fetch(seq, frame) {
    const reference = this.api.reference(seq, frame).then((r) => r.boxes).catch(() => []);
    const ahead = this.ahead && this.ahead.seq === seq && this.ahead.frame === frame ? this.ahead.sensor : null;
    this.ahead = null;
    // Asked for ahead and failed: asked again now, and this time a failure is reported.
    const sensor = ahead ? ahead.then((got) => got ?? this.fetchSensor(seq, frame)) : this.fetchSensor(seq, frame);
    const data = Promise.all([sensor, this.api.annotation(seq, frame)])
      .then(([[points, ground, calibration], annotation]) => [points, ground, annotation, calibration]);
    return { data, reference };
  }

  // What a frame's scan gives, which no save changes: [points, ground, calibration].
  fetchSensor(seq, frame) {
    return Promise.all([this.api.points(seq, frame), this.api.ground(seq, frame),
      this.api.calibration(seq, frame).catch(() => null)]);
  }

  // The next frame's points, ground and calibration, asked for while this one is looked at: N finds
  // them here (and the server has made the frame ready meanwhile).  Its saved boxes are asked for
  // when it opens (they may change meanwhile).
  fetchAhead() {
    const frame = this.neighbour(1);
    this.ahead = frame ? { seq: this.seq, frame, sensor: this.fetchSensor(this.seq, frame).catch(() => null) } : null;
  }

  // The first frame, asked for before the page is built (its URL names it): its data is on the
  // way while the views start.  Used once, by the first open() of that frame.
  prefetch(seq, frame) {
    const fetched = this.fetch(seq, frame);
    fetched.data.catch(() => {}); // open() reports a failure; none is left unhandled here
    this.prefetched = { seq, frame, fetched };
  }

  // Switching frames saves the current one first; a failed save keeps the user here.
  // A second call while one is under way is ignored (two quick N presses open one frame).
  async open(seq, frame) {
    if (this.busy) return false;
    this.busy = true;
    try {
      return await this.load(seq, frame);
    } finally {
      this.busy = false;
    }
  }

  async load(seq, frame) {
    if (this.dirty && !(await this.save())) return false;
    if (this.beforeLeave && !(await this.beforeLeave())) return false; // the world view saves and goes first
    this.emit('loading', { seq, frame });
    const early = this.prefetched;
    this.prefetched = null;
    const fetched = early && early.seq === seq && early.frame === frame && !this.seq ? early.fetched
      : this.fetch(seq, frame);
    const [points, ground, annotation, calibration] = await fetched.data;
    this.seq = seq;
    this.frame = frame;
    this.points = points;
    this.ground = ground;
    this.calibration = calibration;
    this.reference = [];
    fetched.reference.then((boxes) => {
      if (this.seq !== seq || this.frame !== frame) return; // another frame is open by now
      this.reference = boxes;
      this.emit('referenceLoaded');
    });
    this.boxes = annotation.boxes;
    this.revision = annotation.revision;
    this.deletedUnsaved.clear();
    this.painted = null;
    this.paintedChanged = false;
    this.selectedId = null;
    this.dirty = false;
    this.conflict = null;
    this.history.clear();
    this.emit('frameLoaded');
    this.emit('boxesChanged');
    this.emit('selectionChanged');
    this.emit('dirtyChanged');
    return true;
  }

  // Returns true when saved.  A stale revision keeps every edit and says so.
  async save() {
    if (!this.seq) return true;
    try {
      const kept = new Set(this.boxes.map((b) => b.id));
      const deleted = [...this.deletedUnsaved.values()].filter((b) => !kept.has(b.id));
      const painted = this.paintedChanged ? this.painted : null;
      const saved = await this.api.save(this.seq, this.frame, this.revision, this.boxes, deleted, painted);
      this.takeTracks(saved.boxes);
      this.deletedUnsaved.clear();
      this.paintedChanged = false;
      this.revision = saved.revision;
      this.dirty = false;
      this.conflict = null;
      const seq = this.sequence;
      if (seq) seq.revisions[this.frame] = saved.revision;
      this.emit('saved');
      this.emit('dirtyChanged');
      return true;
    } catch (error) {
      if (!(error instanceof ConflictError)) throw error;
      this.conflict = error;
      this.emit('conflict', { error });
      return false;
    }
  }

  // The track ids the server gave the new boxes it saved (a box's track starts when it is kept).
  takeTracks(savedBoxes = []) {
    const given = new Map(savedBoxes.map((b) => [b.id, b.track_id]));
    let changed = false;
    for (const box of this.boxes) {
      const track = given.get(box.id);
      if ((box.track_id ?? null) === null && track !== undefined && track !== null) {
        box.track_id = track;
        changed = true;
      }
    }
    if (changed) this.emit('boxesChanged');
  }

  // After a conflict: save these edits over the newer revision, on the user's say.
  async overwrite() {
    if (!this.conflict) return false;
    this.revision = this.conflict.revision;
    return this.save();
  }

  // After a conflict: drop these edits and load what was saved.
  async reloadSaved() {
    this.dirty = false;
    return this.open(this.seq, this.frame);
  }

  // Undo/redo as the page's buttons and keys do: on the boxes, whatever has the focus.
  undoOrRedo(redo) { if (redo) this.redo(); else this.undo(); }

  neighbour(step) {
    const frames = this.sequence ? this.sequence.frames : [];
    const i = frames.indexOf(this.frame) + step;
    return i >= 0 && i < frames.length ? frames[i] : null;
  }
}
