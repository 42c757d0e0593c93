// Replace all of the frame's boxes at once (propagation from another frame).

export class SetBoxesCommand {
  constructor(editor, boxes, name = 'Replace boxes') {
    this.editor = editor;
    this.before = structuredClone(editor.boxes);
    this.after = structuredClone(boxes);
    this.name = name;
  }

  execute() { this.editor.replaceAll(structuredClone(this.after)); }

  undo() { this.editor.replaceAll(structuredClone(this.before)); }

  toJSON() { return { type: 'SetBoxesCommand', before: this.before, after: this.after }; }
}
