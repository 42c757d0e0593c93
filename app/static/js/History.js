// Undo and redo of commands; rapid commands with the same merge key (one drag) are one step.

const MERGE_MS = 800;

export class History {
  constructor(editor) {
    this.editor = editor;
    this.undos = [];
    this.redos = [];
    this.lastTime = 0;
  }

  execute(command) {
    const last = this.undos[this.undos.length - 1];
    const now = performance.now();
    command.execute();
    if (last && command.mergeKey && last.mergeKey === command.mergeKey && now - this.lastTime < MERGE_MS) {
      last.merge(command);
    } else {
      this.undos.push(command);
    }
    this.lastTime = now;
    this.redos = [];
    this.editor.emit('historyChanged');
  }

  undo() {
    const command = this.undos.pop();
    if (!command) return false;
    command.undo();
    this.redos.push(command);
    this.lastTime = 0;
    this.editor.emit('historyChanged');
    return true;
  }

  redo() {
    const command = this.redos.pop();
    if (!command) return false;
    command.execute();
    this.undos.push(command);
    this.lastTime = 0;
    this.editor.emit('historyChanged');
    return true;
  }

  clear() {
    this.undos = [];
    this.redos = [];
    this.editor.emit('historyChanged');
  }
}
