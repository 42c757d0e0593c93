// An edit of a whole track (its class, a merge, a split) as one undo step: this frame's boxes are
// changed here, the other frames were written by the server, and undo/redo bring each of those
// back to its revision before/after (the server refuses, and says so, where a frame was saved since).

export class TrackEditCommand {
  // written: {frame: [revision before, revision after]} as the server answered the edit;
  // change(box) -> the box after the edit; report(message, kind): the status line.
  constructor(editor, api, { name, written, change, report }) {
    this.editor = editor;
    this.api = api;
    this.name = name;
    this.report = report;
    this.seq = editor.seq;
    this.before = structuredClone(editor.boxes);
    this.after = structuredClone(editor.boxes.map(change));
    this.revisions = Object.fromEntries(Object.entries(written).map(([f, [before, after]]) => [f, { before, after, now: after }]));
    this.first = true;
    this.pending = Promise.resolve(); // server calls one after another, in the order of the keys pressed
  }

  get frames() { return Object.keys(this.revisions).length; }

  execute() {
    this.editor.replaceAll(structuredClone(this.after));
    if (this.first) { this.first = false; return; } // the server has written it already
    this.restore('after', 'Redone');
  }

  undo() {
    this.editor.replaceAll(structuredClone(this.before));
    this.restore('before', 'Undone');
  }

  restore(which, done) {
    if (!this.frames) return;
    this.pending = this.pending.then(async () => {
      const frames = Object.fromEntries(Object.entries(this.revisions).map(([f, r]) => [f, [r.now, r[which]]]));
      try {
        const { revisions } = await this.api.restoreFrames(this.seq, frames);
        for (const [f, revision] of Object.entries(revisions)) this.revisions[f].now = revision;
        await this.editor.loadSequences(); // the frame list and the review see the frames saved
        this.report(`${done} in this frame and ${this.frames} other frame(s): ${this.name.toLowerCase()}.`, 'info');
      } catch (error) {
        this.report(`${done} in this frame only: ${error.message} (the other frames were left as they are).`, 'warn');
      }
    });
  }

  toJSON() { return { type: 'TrackEditCommand', name: this.name, before: this.before, after: this.after }; }
}
