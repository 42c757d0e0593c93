// Each class's size prior: learned from the boxes checked in this project (once enough objects of
// the class are), or the default; the annotator can set a class back to its default and return.

import { Dialog } from './Dialog.js';

const metres = (size) => size.map((v) => v.toFixed(2)).join(' × ');

// dialog: #sizes.
export class ClassSizesDialog extends Dialog {
  constructor(dialog, editor, api, status) {
    super(dialog, editor, api, status);
    // Every save can teach a class its size: an open table follows.
    editor.addEventListener('saved', () => { if (this.isOpen) this.open(); });
  }

  async open() {
    let classes;
    try {
      classes = await this.api.classes();
    } catch (error) {
      this.status(`Could not read the class sizes: ${error.message}`, 'error', 8000);
      return;
    }
    this.editor.sizePriors = classes.size_priors;
    const rows = Object.entries(classes.priors).filter(([, p]) => p.size || p.learned).map(([c, p]) => this.row(c, p));
    this.dialog.querySelector('tbody').replaceChildren(...rows);
    this.dialog.hidden = false;
  }

  row(label, prior) {
    const tr = document.createElement('tr');
    tr.dataset.class = label;
    tr.classList.toggle('learned', prior.source === 'learned');
    const { learned } = prior;
    let from;
    if (prior.source === 'learned') from = `learned from ${learned.objects} checked object(s)`;
    else if (learned) from = 'default (set back by you)';
    else from = `default (${prior.objects} of ${prior.min_objects} checked objects to learn it)`;
    const spread = learned ? `${metres(learned.size)} (± ${metres(learned.spread)})` : '';
    for (const text of [label, prior.size ? metres(prior.size) : '(none)', from, spread]) {
      const td = document.createElement('td');
      td.textContent = text;
      tr.append(td);
    }
    const td = document.createElement('td');
    if (learned) {
      const button = document.createElement('button');
      const reset = prior.source === 'learned';
      button.className = reset ? 'reset' : 'learn';
      button.textContent = reset ? 'use default' : 'use learned';
      button.title = reset ? `complete ${label} boxes to the default size again` : `complete ${label} boxes to the learned size`;
      button.addEventListener('click', () => this.choose(label, reset));
      td.append(button);
    }
    tr.append(td);
    return tr;
  }

  async choose(label, reset) {
    try {
      await this.api.setPrior(label, reset);
      this.status(reset ? `${label}: the default size again.` : `${label}: the size learned in this project.`);
    } catch (error) {
      this.status(`Could not change ${label}'s size: ${error.message}`, 'error', 8000);
    }
    await this.open();
  }
}
