// Points labelled by hand in one stroke (a brush drag, a cluster filled): one undo step.

// Apply `changes` (Map point index -> [semantic, instance], or null: back to the first pass) to the
// painted points `painted` (a Map): what the frame's and the world's setPainted do.
export function applyPainted(painted, changes) {
  for (const [index, value] of changes) {
    if (value === null) painted.delete(index); else painted.set(index, value);
  }
}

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
