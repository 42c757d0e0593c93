// Checking the machine's boxes: U goes to the next unverified box (this frame, then the frames after
// it), Enter accepts it and goes on, the overview opens a track's box, A verifies a whole frame.

import { SetBoxCommand } from '../commands/SetBoxCommand.js';
import { shortId } from '../ObjectTable.js';

export class ReviewController {
  // open(seq, frame): the page's frame opener; panel: the overview (ReviewPanel); table: ObjectTable.
  constructor({ editor, viewer, api, status, open, panel, table }) {
    Object.assign(this, { editor, viewer, api, status, open, panel, table });
    this.turn = Promise.resolve();
  }

  // Select a box and bring it into view.
  show(box) {
    this.editor.select(box.id);
    this.viewer.frameBox(box);
  }

  // From the overview: open the frame and select the track's box there (if it has one).
  async openTrackBox(frame, trackId) {
    const { editor } = this;
    if (frame !== editor.frame) await this.open(editor.seq, frame);
    if (editor.frame !== frame) return; // the switch failed (a save conflict): said already
    const box = editor.boxes.find((b) => b.track_id === trackId);
    if (box) this.show(box);
    else this.status(`Track ${trackId} has no box in ${frame}.`, 'warn');
  }

  // U: the next unverified box: after the selected one in this frame, then in the frames after
  // this one (saved boxes), wrapping round to the start of the recording.
  async nextUnverified() {
    const { editor, status } = this;
    const after = editor.boxes.slice(editor.boxes.findIndex((b) => b.id === editor.selectedId) + 1);
    const here = after.find((b) => !b.verified);
    if (here) { this.show(here); status(`Unverified: ${here.label ?? 'no label'} ${shortId(here.id)} (Enter accepts it).`); return; }
    if (editor.dirty && !(await editor.save())) return;
    let overview;
    try {
      overview = await this.api.review(editor.seq);
    } catch (error) {
      status(`Could not read the recording's boxes: ${error.message}`, 'error', 8000);
      return;
    }
    const list = editor.sequence.frames;
    const k = list.indexOf(editor.frame);
    const order = [...list.slice(k + 1), ...list.slice(0, k + 1)];
    const frame = order.find((f) => overview.unverified[f]?.length);
    if (!frame) { status('Every box of this recording is verified.', 'info', 6000); return; }
    if (frame !== editor.frame) await this.open(editor.seq, frame);
    if (editor.frame !== frame) return;
    const box = editor.boxes.find((b) => !b.verified);
    if (box) {
      this.show(box);
      const left = Object.values(overview.unverified).reduce((n, ids) => n + ids.length, 0);
      status(`Unverified: ${box.label ?? 'no label'} ${shortId(box.id)} in ${frame} (${left} left to check; Enter accepts).`);
    }
  }

  // Enter: the selected box is right: verified, and on to the next one to check.
  async accept() {
    const { editor } = this;
    const box = editor.selected;
    if (box && !box.verified) editor.execute(new SetBoxCommand(editor, box.id, { verified: true }));
    await this.nextUnverified();
  }

  // U and Enter one after another, however fast they come (a second Enter acts on the box the
  // first one moved to).
  inTurn(step) {
    this.turn = this.turn.then(step, step);
    return this.turn;
  }

  async openOverview() {
    if (this.editor.dirty && !(await this.editor.save())) return; // the overview shows saved boxes
    try {
      await this.panel.open();
    } catch (error) {
      this.status(`Could not open the overview: ${error.message}`, 'error', 8000);
    }
  }

  acceptAll() {
    const n = this.table.acceptAll();
    this.status(n ? `${n} box(es) verified (Ctrl+Z undoes).` : 'Every box of this frame is already verified.');
  }

  toggleVerified() {
    const box = this.table.toggleVerified();
    if (box) this.status(`${shortId(box.id)} ${box.verified ? 'no longer verified' : 'verified'}.`);
  }
}
