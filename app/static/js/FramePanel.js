// Sequences and frames: saved / unsaved / untouched marks, previous and next.  The list is
// virtual: only the rows in view exist (a drive of 20,000 frames costs what one of 30 does),
// and a save or an edit updates one row's mark, never the whole list.

const ROW = 18; // px: every row's height (page.css: ol.frames li)
const SPARE = 10; // rows drawn beyond the view on each side, so scrolling shows no gaps

export class FramePanel {
  constructor(element, editor, onOpen) {
    this.element = element;
    this.editor = editor;
    this.onOpen = onOpen;
    this.select = element.querySelector('select.sequence');
    this.list = element.querySelector('ol.frames');
    this.spacer = document.createElement('div');
    this.spacer.className = 'spacer';
    this.list.replaceChildren(this.spacer);
    this.rows = new Map(); // frame -> its <li>, for the rows drawn now
    this.select.addEventListener('change', () => {
      const seq = this.editor.sequences.find((s) => s.id === this.select.value);
      if (seq) this.onOpen(seq.id, seq.frames[0]);
    });
    this.list.addEventListener('scroll', () => this.drawRows());
    editor.addEventListener('sequencesChanged', () => this.render());
    editor.addEventListener('frameLoaded', () => this.render());
    for (const type of ['dirtyChanged', 'saved']) editor.addEventListener(type, () => this.mark(editor.frame));
  }

  render() {
    const { editor } = this;
    this.select.replaceChildren(...editor.sequences.map((s) => new Option(`${s.id} (${s.frames.length})`, s.id)));
    if (editor.seq) this.select.value = editor.seq;
    const seq = editor.sequence;
    if (!seq) return;
    if (this.shown !== seq) {
      this.shown = seq;
      this.index = new Map(seq.frames.map((f, k) => [f, k]));
      this.spacer.style.height = `${seq.frames.length * ROW}px`;
      this.clearRows();
    }
    this.scrollToCurrent();
    this.drawRows();
    for (const frame of this.rows.keys()) this.mark(frame); // the current one moved
  }

  clearRows() {
    for (const li of this.rows.values()) li.remove();
    this.rows.clear();
  }

  // Keep the current frame's row in view (the list scrolls, never the page).
  scrollToCurrent() {
    const k = this.index.get(this.editor.frame);
    if (k === undefined) return;
    const top = k * ROW;
    const view = this.list.clientHeight || ROW * 10;
    if (top < this.list.scrollTop) this.list.scrollTop = top;
    else if (top + ROW > this.list.scrollTop + view) this.list.scrollTop = top + ROW - view;
  }

  drawRows() {
    const seq = this.shown;
    if (!seq) return;
    const view = this.list.clientHeight || ROW * 10;
    const first = Math.max(0, Math.floor(this.list.scrollTop / ROW) - SPARE);
    const last = Math.min(seq.frames.length, Math.ceil((this.list.scrollTop + view) / ROW) + SPARE);
    const wanted = new Set(seq.frames.slice(first, last));
    for (const [frame, li] of this.rows) {
      if (!wanted.has(frame)) { li.remove(); this.rows.delete(frame); }
    }
    for (let k = first; k < last; k += 1) {
      const frame = seq.frames[k];
      if (this.rows.has(frame)) continue;
      const li = document.createElement('li');
      li.textContent = frame;
      li.dataset.frame = frame;
      li.style.top = `${k * ROW}px`;
      li.addEventListener('click', () => this.onOpen(seq.id, frame));
      this.rows.set(frame, li);
      this.list.append(li);
      this.mark(frame);
    }
  }

  // One row's mark: saved, unsaved (the current frame with edits) or untouched.
  mark(frame) {
    const li = this.rows.get(frame);
    const seq = this.shown;
    if (!li || !seq) return;
    const current = frame === this.editor.frame;
    const state = current && this.editor.dirty ? 'unsaved' : (seq.revisions[frame] > 0 ? 'saved' : 'untouched');
    li.className = `${state}${current ? ' current' : ''}`;
    li.title = { unsaved: 'unsaved changes', saved: `saved, revision ${seq.revisions[frame]}`, untouched: 'not annotated' }[state];
  }
}
