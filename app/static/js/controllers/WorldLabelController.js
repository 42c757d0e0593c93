// The static world painted once for a stretch of the drive.  `W` (or "world") swaps the frame's scan
// for the stretch around it: every scan's static points (inside no saved box) aggregated through the
// poses, one point a 10 cm voxel, in this frame's coordinates.  The brush, the lasso and the class menu
// paint it as they paint a scan; its strokes have their own undo steps; Ctrl+S saves it (and leaving it
// does, for another frame too: where that save fails, the world stays).  Each scan then takes the label of where its points lie; a box's points keep the box's.

import { ApiError } from '../api.js';
import { History } from '../History.js';
import { PaintCommand, applyPainted } from '../commands/PaintCommand.js';

const RETRY_MS = 1500;
// What the page may do while the world is shown (keys' actions and buttons by the names main.js gives
// them); the rest edits boxes or tracks, on the scan.
const ALLOWED = new Set(['help', 'escape', 'paintLabels', 'paintWorld', 'digit', 'frameBox', 'topView', 'toggleGround',
  'toggleColour', 'enlargeCamera', 'next', 'previous', '#save', '#prev', '#next', '#undo', '#redo', '#help-button']);
const MAX_TRIES = 400; // ten minutes of odometry

// What the brush paints in the world: the painted display points, and the callback that recolours them.
class WorldTarget {
  constructor(painted, changed) {
    this.painted = painted;
    this.changed = changed;
    this.dirty = false;
  }

  setPainted(changes) {
    applyPainted(this.painted, changes);
    this.dirty = true;
    this.changed([...changes.keys()]);
  }
}

export class WorldLabelController {
  constructor({ editor, viewer, api, status, labels, element }) {
    Object.assign(this, { editor, viewer, api, status, labels, element });
    this.button = element.querySelector('button.world');
    this.button.addEventListener('click', () => this.toggle());
    this.voxel = element.querySelector('select.world-voxel');
    this.voxel.addEventListener('change', async () => { // the same stretch, finer or coarser
      if (this.active && !this.busy && (await this.leave(true))) await this.enter();
    });
    this.active = false;
    this.busy = false;
    this.world = null;
    this.loads = 0; // frames asked for: a world fetched for a frame left meanwhile is not shown
    editor.addEventListener('loading', () => { this.loads += 1; });
    labels.leaveWorld = () => this.leave(true);
    window.addEventListener('beforeunload', (event) => {
      if (this.target?.dirty || this.unsaved) { event.preventDefault(); event.returnValue = ''; }
    });
  }

  // `actions` (name -> function) refused, with a word, while the world is shown, but for ALLOWED.
  guarded(actions) {
    return Object.fromEntries(Object.entries(actions).map(([name, run]) => [name, (...args) => {
      if (!this.active || ALLOWED.has(name)) return run(...args);
      this.status('Boxes and tracks are edited on the scan: W goes back to it.', 'warn');
      return false;
    }]));
  }

  async toggle(on = !this.active) {
    if (this.busy) { if (this.waiting) this.cancelled = true; return; } // W again while the poses are computed: stop
    if (on) await this.enter(); else await this.leave(true);
  }

  async enter() {
    const { editor, viewer, api, status, labels } = this;
    if (this.active) return;
    if (editor.sequence?.kind !== 'sequence') {
      status('The static world is painted on a drive; this recording is a set of unrelated frames.', 'warn');
      return;
    }
    this.busy = true;
    this.cancelled = false;
    try {
      if (editor.dirty && !(await editor.save())) { status('Save the frame first: the world is made of saved boxes.', 'warn'); return; }
      const { seq, frame } = editor;
      const { loads } = this;
      const voxel = this.voxel.value; // the one asked for: a save names it
      const left = () => this.loads !== loads || editor.seq !== seq || editor.frame !== frame;
      status('Putting the stretch\'s static world together…', 'info', 0);
      let world;
      for (let tries = 1; !world; tries += 1) {
        try {
          world = await api.world(seq, frame, voxel);
        } catch (error) {
          // The poses come first (odometry, once a recording): asked again until they are there.
          if (!(error instanceof ApiError && error.status === 503 && error.body.done !== undefined) || tries > MAX_TRIES) {
            status(`No world to paint: ${error.message}`, 'warn', 0);
            return;
          }
          status(`The world needs the sensor's poses: computing them, ${error.body.done} of ${error.body.total} frames… (W stops)`, 'info', 0);
          this.waiting = true;
          await new Promise((resolve) => { setTimeout(resolve, RETRY_MS); });
          this.waiting = false;
          if (this.cancelled) { status('The world was not opened.'); return; }
          if (left()) return;
        }
      }
      if (left()) return;
      if (!labels.active) await labels.toggle(true);
      this.world = { ...world, seq, frame, voxel };
      this.scan = { points: viewer.points, ground: viewer.ground };
      this.frameHistory = editor.history;
      editor.history = new History(editor); // the world's strokes, undone while it is shown
      editor.emit('historyChanged');
      // Another frame asked for while the world is shown: the world is saved first (not saved: the frame stays).
      editor.beforeLeave = () => this.leave(false);
      editor.guard = (command) => {
        if (command instanceof PaintCommand) return true;
        status('The boxes are edited on the scan: W goes back to it.', 'warn');
        return false;
      };
      this.target = new WorldTarget(world.painted, (indices) => labels.recolourSome(indices));
      viewer.setPoints(world.points, world.ground);
      labels.useLabelSet(world.labelSet);
      labels.useTarget(this.target, world.firstPass);
      this.setActive(true);
      const { frames } = world.stretch;
      status(`The static world of ${frames.length} scans (${frames[0]} to ${frames[frames.length - 1]}), `
        + `${viewer.count.toLocaleString('en')} points of ${Math.round(world.stretch.voxel * 100)} cm: paint it; Ctrl+S saves; W goes back to the scan.`
        + (world.warning ? ` Beware: ${world.warning}.` : ''), world.warning ? 'warn' : 'info', 0);
    } finally {
      this.busy = false;
    }
  }

  setActive(on) {
    const count = document.querySelector('#pointcount');
    if (count) count.textContent = `${on ? 'world: ' : ''}${this.viewer.count.toLocaleString('en')} points`;
    this.active = on;
    this.button.setAttribute('aria-pressed', String(on));
    this.element.classList.toggle('world', on);
    document.body.classList.toggle('world-mode', on); // the track edits' panel rests meanwhile
  }

  // Save the world's painted points; true when saved (or nothing to save).
  async save() {
    const { world, target } = this;
    if (!target?.dirty) return true;
    this.unsaved = false;
    try {
      const saved = await this.api.saveWorld(world.seq, world.frame, world.voxel, world.token, world.revision,
        target.painted);
      world.revision = saved.revision;
      target.dirty = false;
      this.status(`Saved the static world (revision ${saved.revision}, ${saved.voxels.toLocaleString('en')} voxels of 5 cm painted).`);
      return true;
    } catch (error) {
      this.unsaved = true; // leaving again leaves them
      this.status(`The world was not saved: ${error.message}. Your strokes are still here: Ctrl+S tries again; `
        + 'leaving the world again (W, L, another frame) leaves them unsaved.', 'error', 0);
      return false;
    }
  }

  // Back to the frame's scan (`restore`: its points again; a frame about to open brings its own).
  // False, and the world still shown with its strokes, where they could not be saved.
  async leave(restore) {
    if (!this.active || this.busy) return !this.active;
    this.busy = true;
    try {
      if (!this.unsaved && !(await this.save())) return false;
    } finally {
      this.busy = false;
    }
    this.unsaved = false;
    const { editor, viewer, labels } = this;
    editor.history = this.frameHistory;
    editor.guard = null;
    editor.beforeLeave = null;
    editor.emit('historyChanged');
    labels.useTarget(editor);
    if (restore) viewer.setPoints(this.scan.points, this.scan.ground);
    this.setActive(false);
    this.target = null;
    this.scan = null;
    if (restore && labels.active) {
      try { await labels.refresh(); } catch (error) { this.status(`Point labels unavailable: ${error.message}`, 'error'); }
    }
    return true;
  }
}
