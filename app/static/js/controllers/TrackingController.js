// Boxes carried through time: from the previous frame (T), through the next frames as a job,
// filled between a track's keyframes, and a track turned round (F).

import { SetBoxCommand } from '../commands/SetBoxCommand.js';
import { SetBoxesCommand } from '../commands/SetBoxesCommand.js';
import { TrackEditCommand } from '../commands/TrackEditCommand.js';
import { shortId } from '../ObjectTable.js';

const NOT_A_RECORDING = 'These are unrelated frames (a frame set, not a recording)';

export class TrackingController {
  // proposeNew: the "tracking proposes new objects" checkbox, kept for the next visit.
  constructor({ editor, api, status, proposeNew }) {
    Object.assign(this, { editor, api, status, proposeNew });
    proposeNew.checked = localStorage.getItem('latte.proposeNew') !== 'off';
    proposeNew.addEventListener('change', (e) => localStorage.setItem('latte.proposeNew', e.target.checked ? 'on' : 'off'));
    editor.addEventListener('loading', (e) => this.trackAhead(e.detail));
  }

  // N into a frame nobody saved, from the saved frame shown: the page will track into it once it is
  // open, so the server is asked now, while the frame's points load (saved first: 'loading' comes
  // after the save).  track() takes the answer if the frame opens empty.
  trackAhead({ seq, frame }) {
    const { editor } = this;
    const revisions = editor.sequence?.revisions ?? {};
    this.early = null;
    if (!this.inRecording || seq !== editor.seq || frame !== editor.neighbour(1) || (revisions[frame] ?? 0) > 0
        || !(revisions[editor.frame] > 0)) return;
    const answer = this.api.propagate(seq, editor.frame, frame, this.proposeNew.checked);
    answer.catch(() => {}); // track() reports a failure; an answer not taken is no error
    this.early = { seq, previous: editor.frame, frame, proposeNew: this.proposeNew.checked, answer };
  }

  propagate(previous) {
    const { editor } = this;
    const early = this.early;
    this.early = null;
    if (early && early.seq === editor.seq && early.previous === previous && early.frame === editor.frame
        && early.proposeNew === this.proposeNew.checked) return early.answer;
    return this.api.propagate(editor.seq, previous, editor.frame, this.proposeNew.checked);
  }

  get inRecording() { return this.editor.sequence?.kind === 'sequence'; }

  // Carry the previous frame's saved boxes into this one (its own boxes are kept and matched).
  async track() {
    const { editor, status } = this;
    if (!this.inRecording) { status(`${NOT_A_RECORDING}: nothing is tracked between them.`, 'warn'); return; }
    const previous = editor.neighbour(-1);
    if (!previous) { status('The first frame has no previous frame to track from.', 'warn'); return; }
    if (editor.dirty && !(await editor.save())) return;
    try {
      const result = await this.propagate(previous);
      editor.execute(new SetBoxesCommand(editor, result.boxes, 'Track from previous frame'));
      const parts = [`${result.refound} re-found`, `${result.predicted} predicted (check them)`];
      if (result.new) parts.push(`${result.new} new object(s) proposed`);
      if (result.hidden?.length) parts.push(`${result.hidden.length} hidden here (no points; looked for next frame)`);
      if (result.associated) parts.push(`${result.associated} matched to boxes here`);
      if (result.merged) parts.push(`${result.merged} met a box of another track here (kept, no second box)`);
      status(`Tracked from ${previous}: ${parts.join(', ')}.`, 'info', 8000);
    } catch (error) {
      status(`Tracking failed: ${error.message}`, 'error');
    }
  }

  // Carry this frame's tracks through the next frames, each saved as it is reached.
  async trackThrough(count = 10) {
    const { editor, status, api } = this;
    if (!this.inRecording) { status(`${NOT_A_RECORDING}: nothing is tracked between them.`, 'warn'); return; }
    if (editor.dirty && !(await editor.save())) return;
    status(`Tracking through the next ${count} frames…`, 'info', 0);
    try {
      // The server runs it as a job: its progress here, with a way to stop it (frames done stay saved).
      const progress = (done, total, job) => status(`Tracking through the next ${count} frames… ${done} of ${total}`,
        'info', 0, { label: 'cancel', run: () => api.cancelJob(job) });
      const result = await api.trackThrough(editor.seq, editor.frame, count, false, progress);
      await editor.loadSequences(); // the frame list shows the frames now saved
      const lost = Object.entries(result.lost).map(([track, frame]) => `${track} (last box in ${frame})`);
      status(`${result.cancelled ? 'Cancelled: t' : 'T'}racked through ${result.frames.length} frame(s)`
        + `${lost.length ? `; lost: track ${lost.join(', ')}` : ''}`
        + `${result.notes.length ? ` (${result.notes.join('; ')})` : ''}. The boxes are unverified: check them.`,
      lost.length ? 'warn' : 'info', 12000);
    } catch (error) {
      status(`Tracking failed: ${error.message}`, 'error', 8000);
    }
  }

  // Fill the frames between the selected box's track's keyframes (saved, unverified: check them).
  async interpolate() {
    const { editor, status } = this;
    if (!this.inRecording) { status(`${NOT_A_RECORDING}: nothing lies between them.`, 'warn'); return; }
    const box = editor.selected;
    if (!box || box.track_id === null || box.track_id === undefined) {
      status('Select a box of the track to interpolate (a track needs boxes in two frames).', 'warn');
      return;
    }
    if (editor.dirty && !(await editor.save())) return;
    try {
      let result = null;
      for (let tries = 0; !result; tries++) {
        try {
          result = await this.api.interpolate(editor.seq, box.track_id, true);
        } catch (error) {
          // Without OXTS the sensor's poses come from odometry, computed once in the background.
          if (error.error !== 'poses_computing' || tries > 120) throw error;
          status(`${error.message.split(':')[0]}…`, 'info', 0);
          await new Promise((resolve) => setTimeout(resolve, 1000));
        }
      }
      const made = Object.keys(result.boxes).length;
      const kept = made - result.written.length;
      await editor.loadSequences(); // the frame list shows the frames now saved
      status(`Track ${box.track_id}: ${result.written.length} frame(s) filled between ${result.keyframes.join(', ')}`
        + `${kept ? ` (${kept} kept: a verified box is there)` : ''}; they are unverified, check them.`, 'info', 10000);
    } catch (error) {
      status(`Interpolation failed: ${error.message}`, 'error', 8000);
    }
  }

  // F: the selected box faces the other way (one undo step).  In a recording the tracker carried that
  // heading on: the track's unverified boxes in the later frames are turned too (saved there at once,
  // and undone with this frame's box).
  async flip() {
    const { editor, status } = this;
    const box = editor.selected;
    if (!box) { status('Select a box to flip.', 'warn'); return; }
    const yaw = Math.atan2(Math.sin(box.yaw + Math.PI), Math.cos(box.yaw + Math.PI));
    const flipHere = () => {
      const command = new SetBoxCommand(editor, box.id, { yaw });
      command.name = 'Flip box';
      editor.execute(command);
    };
    if (!this.inRecording || box.track_id === null || box.track_id === undefined) {
      flipHere();
      status(`${shortId(box.id)} flipped: it faces the other way.`);
      return;
    }
    let revisions;
    try {
      ({ revisions } = await this.api.flipTrack(editor.seq, box.track_id, editor.frame));
    } catch (error) {
      flipHere();
      status(`Flipped here; the later frames were not: ${error.message}`, 'error', 8000);
      return;
    }
    if (!editor.box(box.id)) return; // the box went while the server answered
    const command = new TrackEditCommand(editor, this.api, { name: `Flip track ${box.track_id}`, written: revisions,
      change: (b) => (b.id === box.id ? { ...b, yaw } : b), report: status });
    editor.execute(command);
    if (command.frames) await editor.loadSequences();
    status(`${shortId(box.id)} flipped${command.frames ? `, and track ${box.track_id}'s unverified boxes in ${command.frames} later frame(s) (saved; undo turns them back too)` : ''}.`);
  }
}
