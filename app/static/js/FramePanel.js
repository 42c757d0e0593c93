// Sequences and frames: saved / unsaved / untouched marks, previous and next.

export class FramePanel {
  constructor(element, editor, onOpen) {
    this.element = element;
    this.editor = editor;
    this.onOpen = onOpen;
    this.select = element.querySelector('select.sequence');
    this.list = element.querySelector('ol.frames');
    this.select.addEventListener('change', () => {
      const seq = this.editor.sequences.find((s) => s.id === this.select.value);
      if (seq) this.onOpen(seq.id, seq.frames[0]);
    });
    for (const type of ['sequencesChanged', 'frameLoaded', 'dirtyChanged', 'saved']) {
      editor.addEventListener(type, () => this.render());
    }
  }

  render() {
    const { editor } = this;
    this.select.replaceChildren(...editor.sequences.map((s) => new Option(`${s.id} (${s.frames.length})`, s.id)));
    if (editor.seq) this.select.value = editor.seq;
    const seq = editor.sequence;
    if (!seq) return;
    this.list.replaceChildren(...seq.frames.map((frame) => {
      const li = document.createElement('li');
      li.textContent = frame;
      li.dataset.frame = frame;
      const current = frame === editor.frame;
      const state = current && editor.dirty ? 'unsaved' : (seq.revisions[frame] > 0 ? 'saved' : 'untouched');
      li.className = `${state}${current ? ' current' : ''}`;
      li.title = { unsaved: 'unsaved changes', saved: `saved, revision ${seq.revisions[frame]}`, untouched: 'not annotated' }[state];
      li.addEventListener('click', () => this.onOpen(seq.id, frame));
      return li;
    }));
    this.list.querySelector('.current')?.scrollIntoView({ block: 'nearest' });
  }
}
