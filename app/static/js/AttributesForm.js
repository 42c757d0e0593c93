// The selected box's attributes beyond its class: occlusion and truncation (the annotator's, or
// "auto": what the export computes, shown beside), and the free flags the class configuration names
// for its class.  Each change is one command (one undo step); the attributes save with the box.

import { SetBoxCommand } from './commands/SetBoxCommand.js';

export class AttributesForm {
  constructor(element, editor, api) {
    Object.assign(this, { element, editor, api });
    this.occluded = element.querySelector('select.occluded');
    this.truncated = element.querySelector('input.truncated');
    this.computed = element.querySelector('.computed');
    this.flags = element.querySelector('.flags');
    this.asked = 0; // the newest visibility request: an older answer arriving late is dropped
    this.occluded.addEventListener('change', () => this.set('occluded', this.occluded.value === '' ? null : Number(this.occluded.value)));
    this.truncated.addEventListener('change', () => this.applyTruncated());
    this.truncated.addEventListener('keydown', (event) => {
      if (event.key === 'Enter') { event.preventDefault(); this.applyTruncated(); this.truncated.blur(); }
      if (event.key === 'Escape') { this.render(); this.truncated.blur(); }
    });
    editor.addEventListener('sequencesChanged', () => this.levels());
    editor.addEventListener('selectionChanged', () => this.render(true));
    editor.addEventListener('boxesChanged', () => this.render());
  }

  levels() {
    const names = this.editor.occlusionLevels ?? {};
    this.occluded.replaceChildren(new Option('auto', ''),
      ...Object.entries(names).map(([level, name]) => new Option(`${level} ${name}`, level)));
  }

  // The box's attributes with `key` set to `value` (null: back to auto, the key removed).
  set(key, value) {
    const box = this.editor.selected;
    if (!box) return;
    const attributes = { ...(box.attributes ?? {}) };
    if (value === null || (Array.isArray(value) && value.length === 0)) delete attributes[key];
    else attributes[key] = value;
    if (JSON.stringify(attributes) === JSON.stringify(box.attributes ?? {})) return;
    this.editor.execute(new SetBoxCommand(this.editor, box.id, { attributes }));
  }

  applyTruncated() {
    const text = this.truncated.value.trim();
    const value = Number(text);
    if (text !== '' && !(Number.isFinite(value) && value >= 0 && value <= 1)) {
      this.truncated.classList.add('invalid');
      this.computed.textContent = `truncated must be a number from 0 to 1, not "${text.slice(0, 12)}"`;
      return;
    }
    this.truncated.classList.remove('invalid');
    this.set('truncated', text === '' ? null : value);
  }

  render(selected = false) {
    const box = this.editor.selected;
    this.element.hidden = !box;
    if (!box) return;
    const attributes = box.attributes ?? {};
    this.occluded.value = attributes.occluded ?? '';
    if (document.activeElement !== this.truncated) this.truncated.value = attributes.truncated ?? '';
    const names = this.editor.classAttributes?.[box.label] ?? [];
    const set = new Set(attributes.flags ?? []);
    const shown = [...names, ...[...set].filter((f) => !names.includes(f))]; // an imported flag stays shown
    if (this.flags.dataset.shown !== `${box.id}:${shown.join('|')}`) {
      this.flags.dataset.shown = `${box.id}:${shown.join('|')}`;
      this.flags.replaceChildren(...shown.map((name) => {
        const label = document.createElement('label');
        const check = document.createElement('input');
        check.type = 'checkbox';
        check.dataset.flag = name;
        check.addEventListener('change', () => {
          const flags = new Set(this.editor.selected?.attributes?.flags ?? []);
          if (check.checked) flags.add(name); else flags.delete(name);
          this.set('flags', shown.filter((f) => flags.has(f)));
        });
        label.append(check, ` ${name}`);
        return label;
      }));
    }
    for (const check of this.flags.querySelectorAll('input')) check.checked = set.has(check.dataset.flag);
    if (selected || this.lastGeometry !== this.geometry(box)) this.ask(box);
  }

  geometry(box) { return JSON.stringify([box.id, box.center, box.size, box.yaw]); }

  // What the export would write where the annotator sets nothing, beside the fields.
  async ask(box) {
    this.lastGeometry = this.geometry(box);
    const asked = ++this.asked;
    let seen;
    try {
      seen = await this.api.visibility(this.editor.seq, this.editor.frame, box);
    } catch (error) {
      if (asked === this.asked) this.computed.textContent = `auto values unavailable: ${error.message}`;
      return;
    }
    if (asked !== this.asked) return;
    const level = this.editor.occlusionLevels?.[String(seen.occluded)] ?? seen.occluded;
    const share = seen.occluded_share === null ? '' : ` (${Math.round(seen.occluded_share * 100)} % of ${seen.rays} rays hidden)`;
    const cut = seen.truncated === null ? 'out of the camera\'s view' : `truncated ${seen.truncated.toFixed(2)}`;
    this.computed.textContent = `auto: ${level}${share}, ${cut}`;
    this.truncated.placeholder = seen.truncated === null ? 'auto' : `auto ${seen.truncated.toFixed(2)}`;
    this.occluded.options[0].textContent = `auto (${seen.occluded})`;
  }
}
