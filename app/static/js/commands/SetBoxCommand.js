// Replace a box's fields (geometry, label, verified...); a drag sends many with one merge key.

export class SetBoxCommand {
  constructor(editor, id, changes, mergeKey = null) {
    this.editor = editor;
    this.before = structuredClone(editor.box(id));
    this.after = { ...structuredClone(this.before), ...structuredClone(changes) };
    this.mergeKey = mergeKey;
    this.name = 'Edit box';
  }

  execute() { this.editor.replaceBox(structuredClone(this.after)); }

  undo() { this.editor.replaceBox(structuredClone(this.before)); }

  merge(next) { this.after = next.after; }

  toJSON() { return { type: 'SetBoxCommand', before: this.before, after: this.after }; }
}
