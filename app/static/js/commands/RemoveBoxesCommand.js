// Delete several boxes at once (the object table's selection): one undo step.
export class RemoveBoxesCommand {
  constructor(editor, ids) {
    this.editor = editor;
    const wanted = new Set(ids);
    this.removed = editor.boxes.map((b, index) => ({ box: structuredClone(b), index })).filter((r) => wanted.has(r.box.id));
    this.name = `Delete ${this.removed.length} boxes`;
  }

  execute() {
    for (const { box } of this.removed) {
      this.editor.deleteBox(box.id);
      this.editor.noteDeleted(box); // remembered by the server at the next save: not proposed there again
    }
  }

  undo() {
    for (const { box, index } of this.removed) { // ascending positions: each goes back where it was
      this.editor.noteDeleted(box, false);
      this.editor.insertBox(structuredClone(box), index);
    }
  }

  toJSON() { return { type: 'RemoveBoxesCommand', boxes: this.removed.map((r) => r.box) }; }
}
