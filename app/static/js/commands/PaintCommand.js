// Points labelled by hand in one stroke (a brush drag, a cluster filled): one undo step.

export class PaintCommand {
  // changes: Map point index -> [before, after], each [semantic, instance] or null (the first pass's).
  constructor(editor, changes) {
    this.editor = editor;
    this.changes = changes;
    this.name = 'Paint points';
  }

  execute() { this.editor.setPainted(new Map([...this.changes].map(([k, [, after]]) => [k, after]))); }

  undo() { this.editor.setPainted(new Map([...this.changes].map(([k, [before]]) => [k, before]))); }

  toJSON() { return { type: 'PaintCommand', points: this.changes.size }; }
}
