// The frame's revisions: who saved each and when; any old one can be restored as a new revision.

import { Dialog } from './Dialog.js';

// dialog: #history.
export class HistoryDialog extends Dialog {
  async open() {
    const { editor } = this;
    if (editor.dirty && !(await editor.save())) return;
    let listing;
    try {
      listing = await this.api.history(editor.seq, editor.frame);
    } catch (error) {
      this.status(`Could not read the history: ${error.message}`, 'error', 8000);
      return;
    }
    this.dialog.querySelector('.frame').textContent = `${editor.frame}: ${listing.revisions.length} revision(s)`;
    const rows = [...listing.revisions].reverse().map((r) => this.row(r));
    if (!rows.length) {
      const tr = document.createElement('tr');
      const td = document.createElement('td');
      td.colSpan = 5;
      td.textContent = 'Nothing saved in this frame yet.';
      tr.append(td);
      rows.push(tr);
    }
    this.dialog.querySelector('tbody').replaceChildren(...rows);
    this.dialog.hidden = false;
  }

  row(r) {
    const { editor } = this;
    const tr = document.createElement('tr');
    tr.classList.toggle('current', r.revision === editor.revision);
    for (const text of [r.revision, r.user ?? '(no name)', r.time ?? '', r.boxes]) {
      const td = document.createElement('td');
      td.textContent = String(text);
      tr.append(td);
    }
    const td = document.createElement('td');
    if (r.revision !== editor.revision) {
      const button = document.createElement('button');
      button.className = 'restore';
      button.textContent = 'restore';
      button.title = `save revision ${r.revision}'s boxes again as revision ${editor.revision + 1}`;
      button.addEventListener('click', () => this.restore(r.revision));
      td.append(button);
    }
    tr.append(td);
    return tr;
  }

  async restore(old) {
    const { editor } = this;
    try {
      const saved = await this.api.restore(editor.seq, editor.frame, editor.revision, old);
      this.close();
      editor.dirty = false;
      await editor.open(editor.seq, editor.frame);
      this.status(`Revision ${old} restored as revision ${saved.revision}.`);
    } catch (error) {
      this.status(`Could not restore: ${error.message}`, 'error', 8000);
    }
  }
}
