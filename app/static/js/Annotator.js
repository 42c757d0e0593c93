// The annotator's name, kept in this browser; every save goes under it.  Before the first save of a
// browser with no name set, the name is asked for once (AskName.js).

import { AskName } from './AskName.js';

export class Annotator {
  // field: the header's #annotator input; dialog: #ask-name.
  constructor(field, dialog, editor, api, status) {
    this.field = field;
    this.api = api;
    field.value = localStorage.getItem('latte.user') ?? '';
    this.set(field.value);
    field.addEventListener('change', () => {
      this.set(field.value);
      status(api.user ? `Saving as ${api.user}.` : 'Saving without a name.');
    });
    field.addEventListener('keydown', (event) => { if (event.key === 'Enter') field.blur(); }); // the keys are the page's again
    this.ask = new AskName(dialog, () => Boolean(api.user), (name) => { field.value = name; this.set(name); });
    const save = editor.save.bind(editor);
    editor.save = async () => { await this.ask.once(); return save(); };
  }

  get asking() { return !this.ask.dialog.hidden; }

  set(name) {
    const clean = name.trim();
    this.api.user = clean || null;
    this.field.classList.toggle('missing', !clean);
    if (clean) localStorage.setItem('latte.user', clean); else localStorage.removeItem('latte.user');
  }
}
