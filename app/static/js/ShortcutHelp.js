// The `?` overlay: every keyboard shortcut of the page, from the one table (keymap.js).

import { SHORTCUTS } from './keymap.js';

export class ShortcutHelp {
  constructor(element) {
    this.element = element;
    const list = element.querySelector('dl');
    for (const { label, help } of SHORTCUTS) {
      const dt = document.createElement('dt');
      dt.textContent = label;
      const dd = document.createElement('dd');
      dd.textContent = help;
      list.append(dt, dd);
    }
    element.addEventListener('click', () => this.toggle(false));
  }

  toggle(show = this.element.hidden) { this.element.hidden = !show; }
}
