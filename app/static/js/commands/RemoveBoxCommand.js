export class RemoveBoxCommand {
  constructor(editor, id) {
    this.editor = editor;
    this.box = structuredClone(editor.box(id));
    this.index = editor.boxes.findIndex((b) => b.id === id);
    this.name = 'Delete box';
  }

  execute() {
    this.editor.deleteBox(this.box.id);
    this.editor.noteDeleted(this.box); // remembered by the server at the next save: not proposed there again
  }

  undo() {
    this.editor.noteDeleted(this.box, false);
    this.editor.insertBox(structuredClone(this.box), this.index);
    this.editor.select(this.box.id);
  }

  toJSON() { return { type: 'RemoveBoxCommand', box: this.box }; }
}
