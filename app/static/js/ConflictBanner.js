// A save refused because someone saved the frame meanwhile: the banner says so and offers to keep
// editing, reload their version, or save this one over it.

export class ConflictBanner {
  constructor(el, editor, status) {
    this.el = el;
    editor.addEventListener('conflict', (e) => this.show(e.detail.error));
    editor.addEventListener('frameLoaded', () => { el.hidden = true; });
    el.querySelector('.keep').addEventListener('click', () => { el.hidden = true; });
    el.querySelector('.reload').addEventListener('click', () => editor.reloadSaved());
    el.querySelector('.overwrite').addEventListener('click', async () => {
      if (await editor.overwrite()) { el.hidden = true; status('Saved your version over the newer one.'); }
    });
  }

  show(error) {
    const detail = error.message.trim();
    this.el.querySelector('.detail').textContent = /[.!?]$/.test(detail) ? detail : `${detail}.`;
    this.el.hidden = false;
  }
}
