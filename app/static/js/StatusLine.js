// The status line under the view: one message at a time, gone after `ms` (0: it stays), with at
// most one button (`action`: {label, run}, a refused one-click's offer or a job's cancel).

export class StatusLine {
  constructor(el) {
    this.el = el;
    this.timer = null;
  }

  show(text, kind = 'info', ms = 4000, action = null) {
    const button = this.el.querySelector('.action');
    this.el.querySelector('.text').textContent = text;
    this.el.className = kind;
    button.hidden = !action;
    button.textContent = action ? action.label : '';
    button.onclick = action ? () => { button.hidden = true; action.run(); } : null;
    clearTimeout(this.timer);
    if (ms) this.timer = setTimeout(() => this.show('', '', 0), ms);
  }
}
