// The 3D view's handle drags: the viewer reports a handle grabbed and the mouse ray as it
// moves; a BoxDragger turns the ray into box geometry; every step of one drag shares a merge
// key, so the whole drag is one undo step.

import { BoxDragger } from './BoxDragger.js';
import { SetBoxCommand } from './commands/SetBoxCommand.js';

export class HandleDrag {
  constructor(viewer, editor) {
    this.editor = editor;
    this.current = null; // {id, boxId, handle, tool}
    viewer.addEventListener('dragstart', (e) => { this.current = { ...e.detail, tool: null }; });
    viewer.addEventListener('drag', (e) => this.move(e.detail));
    viewer.addEventListener('dragend', () => { this.current = null; });
  }

  move({ boxId, handle, ray }) {
    const box = this.editor.box(boxId);
    if (!box || !this.current) return;
    this.current.tool ??= new BoxDragger(box, handle, ray);
    const changes = this.current.tool.update(ray);
    if (changes) this.editor.execute(new SetBoxCommand(this.editor, box.id, changes, `drag-${this.current.id}`));
  }
}
