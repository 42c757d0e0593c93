// Delete one box (Delete on the selected box): RemoveBoxesCommand's, with the box selected again on undo.
import { RemoveBoxesCommand } from './RemoveBoxesCommand.js';

export class RemoveBoxCommand extends RemoveBoxesCommand {
  constructor(editor, id) {
    super(editor, [id]);
    this.name = 'Delete box';
  }

  undo() {
    super.undo();
    this.editor.select(this.removed[0].box.id);
  }

  toJSON() { return { type: 'RemoveBoxCommand', box: this.removed[0].box }; }
}
