// What the page's dialogs share: the editor, the server, the status line, and a close button.

export class Dialog {
  // dialog: the dialog's element (hidden when closed); status(text, kind, ms): the status line.
  constructor(dialog, editor, api, status) {
    this.dialog = dialog;
    this.editor = editor;
    this.api = api;
    this.status = status;
    dialog.querySelector('.close').addEventListener('click', () => this.close());
  }

  get isOpen() { return !this.dialog.hidden; }

  close() { this.dialog.hidden = true; }
}
