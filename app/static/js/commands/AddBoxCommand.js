export class AddBoxCommand {
  constructor(editor, box) {
    this.editor = editor;
    this.box = structuredClone(box);
    this.name = 'Add box';
  }

  execute() {
    this.editor.insertBox(structuredClone(this.box));
    this.editor.select(this.box.id);
  }

  undo() { this.editor.deleteBox(this.box.id); }

  toJSON() { return { type: 'AddBoxCommand', box: this.box }; }
}
