// Copy and paste boxes between frames: Ctrl+C copies the selected box (every box of the frame when
// none is selected), Ctrl+V pastes them into the frame shown, one undo step.  A pasted box is the
// annotator's own (source "manual", unverified, to be checked where it lands); in the recording it was
// copied from it keeps its track (the same object, a parked car) unless that track already has a box
// here, and into its own frame it lands a metre aside, a new object.

import { SetBoxesCommand } from '../commands/SetBoxesCommand.js';

function newId() {
  const bytes = crypto.getRandomValues(new Uint8Array(6));
  return Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join('');
}

export class ClipboardController {
  constructor({ editor, status }) {
    Object.assign(this, { editor, status });
    this.copied = null; // {seq, frame, boxes}
  }

  copy() {
    const { editor } = this;
    const boxes = editor.selected ? [editor.selected] : editor.boxes;
    if (!boxes.length) { this.status('Nothing to copy: this frame has no boxes.', 'warn'); return; }
    this.copied = { seq: editor.seq, frame: editor.frame, boxes: structuredClone(boxes) };
    const what = boxes.length === 1 ? `box ${boxes[0].id} (${boxes[0].label ?? 'no class'})` : `${boxes.length} boxes`;
    this.status(`Copied ${what} of ${editor.frame}: Ctrl+V pastes into the frame shown.`);
  }

  paste() {
    const { editor, copied } = this;
    if (!copied) { this.status('Nothing copied yet: select a box (or none, for all) and press Ctrl+C.', 'warn'); return; }
    const here = copied.seq === editor.seq && copied.frame === editor.frame;
    const tracks = new Set(editor.boxes.map((b) => b.track_id).filter((t) => t !== null && t !== undefined));
    const pasted = copied.boxes.map((b) => ({
      ...structuredClone(b),
      id: newId(),
      center: here ? [b.center[0] + 1, b.center[1] + 1, b.center[2]] : [...b.center],
      track_id: copied.seq === editor.seq && !here && !tracks.has(b.track_id) ? (b.track_id ?? null) : null,
      source: 'manual',
      verified: false,
      attributes: { pasted_from: copied.frame },
    }));
    editor.execute(new SetBoxesCommand(editor, [...editor.boxes, ...pasted], 'Paste boxes'));
    if (pasted.length === 1) editor.select(pasted[0].id);
    this.status(`Pasted ${pasted.length} box(es) from ${copied.frame}, unverified: check them here.`);
  }
}
