// The sequence overview: one row per track, one cell per frame (verified, machine-made,
// predicted, missing), from GET /api/sequences/<seq>/review.  Drawn on one canvas the size of
// the view, whatever the recording's length: only the cells in view are drawn as it scrolls.
// A click on a cell opens that frame with the track's box selected.

const LABEL_W = 120; // px: the track column on the left
const HEAD_H = 18; // px: the frame ruler on top
const ROW_H = 14;
const COLOURS = { v: '#43a047', m: '#f9a825', p: '#ef5350', '-': '#5d2a2a', '.': null };
const NAMES = { v: 'verified', m: 'machine-made (check it)', p: 'predicted, not re-found (check it)',
  '-': 'missing (no box between the track\'s first and last)', '.': '' };

export class ReviewPanel {
  constructor(element, editor, api, onPick) {
    this.element = element;
    this.editor = editor;
    this.api = api;
    this.onPick = onPick; // (frame, trackId) -> opens the frame and selects the track's box
    this.scroller = element.querySelector('.grid-scroll');
    this.sizer = element.querySelector('.grid-sizer');
    this.canvas = element.querySelector('canvas.grid');
    this.hover = element.querySelector('.hover');
    this.data = null;
    this.scroller.addEventListener('scroll', () => this.draw());
    this.canvas.addEventListener('mousemove', (e) => this.describe(e));
    this.canvas.addEventListener('click', (e) => this.pick(e));
    element.querySelector('.close').addEventListener('click', () => this.close());
    element.addEventListener('click', (e) => { if (e.target === element) this.close(); });
    window.addEventListener('resize', () => { if (!this.element.hidden) this.layout(); });
  }

  get isOpen() { return !this.element.hidden; }

  async open() {
    this.data = await this.api.review(this.editor.seq);
    this.element.hidden = false;
    this.summarise();
    this.layout();
    this.scrollToCurrent();
  }

  close() { this.element.hidden = true; }

  summarise() {
    const { counts, tracks, untracked, unverified, twins = {} } = this.data;
    const check = counts['machine-made'] + counts.predicted;
    const frames = Object.keys(unverified).length;
    const parts = [`${tracks.length} track(s)`, `${counts.verified} verified`,
      `${check} to check in ${frames} frame(s)`, `${counts.missing} missing`];
    if (untracked.length) parts.push(`${untracked.length} box(es) without a track`);
    const twinFrames = Object.keys(twins);
    if (twinFrames.length) parts.push(`one object boxed twice in ${twinFrames.length} frame(s): ${twinFrames.slice(0, 3).join(', ')}`);
    this.element.querySelector('.summary').textContent = parts.join(' · ');
    this.element.querySelector('.empty').hidden = tracks.length > 0;
  }

  // Cells as wide as fit the view (at least 4 px: then it scrolls).
  layout() {
    const frames = this.data.frames.length;
    const width = this.scroller.clientWidth - LABEL_W;
    this.cell = Math.max(4, Math.min(16, Math.floor(width / Math.max(frames, 1))));
    this.sizer.style.width = `${LABEL_W + frames * this.cell}px`;
    this.sizer.style.height = `${HEAD_H + this.data.tracks.length * ROW_H}px`;
    // As tall as its rows (and a scroll bar), up to the stylesheet's limit.
    this.scroller.style.height = '';
    const most = this.scroller.clientHeight;
    this.scroller.style.height = `${Math.min(most, HEAD_H + this.data.tracks.length * ROW_H + 18)}px`;
    const ratio = window.devicePixelRatio || 1;
    const w = this.scroller.clientWidth;
    const h = this.scroller.clientHeight;
    this.canvas.width = w * ratio;
    this.canvas.height = h * ratio;
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    this.draw();
  }

  scrollToCurrent() {
    const k = this.data.frames.indexOf(this.editor.frame);
    const view = this.scroller.clientWidth - LABEL_W;
    if (k >= 0) this.scroller.scrollLeft = Math.max(0, k * this.cell - view / 2);
  }

  draw() {
    if (!this.data) return;
    const { frames, tracks } = this.data;
    const ctx = this.canvas.getContext('2d');
    const ratio = window.devicePixelRatio || 1;
    const left = this.scroller.scrollLeft;
    const top = this.scroller.scrollTop;
    this.canvas.style.transform = `translate(${left}px, ${top}px)`;
    const w = this.canvas.width / ratio;
    const h = this.canvas.height / ratio;
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.fillStyle = '#161920';
    ctx.fillRect(0, 0, w, h);
    const c = this.cell;
    const first = Math.max(0, Math.floor(left / c));
    const last = Math.min(frames.length - 1, Math.ceil((left + w - LABEL_W) / c));
    const row0 = Math.max(0, Math.floor(top / ROW_H));
    const row1 = Math.min(tracks.length - 1, Math.ceil((top + h - HEAD_H) / ROW_H));
    const current = frames.indexOf(this.editor.frame);
    for (let r = row0; r <= row1; r += 1) {
      const y = HEAD_H + r * ROW_H - top;
      const cells = tracks[r].cells;
      for (let k = first; k <= last; k += 1) {
        const colour = COLOURS[cells[k]];
        if (!colour) continue;
        ctx.fillStyle = colour;
        ctx.fillRect(LABEL_W + k * c - left, y + 1, Math.max(1, c - (c > 5 ? 1 : 0)), ROW_H - 2);
      }
    }
    if (current >= first && current <= last) { // the frame shown now
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 1;
      ctx.strokeRect(LABEL_W + current * c - left + 0.5, HEAD_H - 2, c - 1, h);
    }
    // The ruler and the track names stay put while the cells scroll under them.
    ctx.fillStyle = '#1f232b';
    ctx.fillRect(0, 0, w, HEAD_H);
    ctx.fillRect(0, 0, LABEL_W, h);
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillStyle = '#9aa4b5';
    const every = Math.max(1, Math.ceil(60 / c));
    for (let k = Math.ceil(first / every) * every; k <= last; k += every) {
      const x = LABEL_W + k * c - left;
      if (x >= LABEL_W) ctx.fillText(String(k), x, 12);
    }
    for (let r = row0; r <= row1; r += 1) {
      const y = HEAD_H + r * ROW_H - top;
      if (y < HEAD_H - 2) continue;
      ctx.fillText(`${tracks[r].track_id} ${tracks[r].label ?? ''}`.slice(0, 18), 4, y + 11);
    }
  }

  // The (frame index, row) under a mouse event, or null.
  at(event) {
    const rect = this.canvas.getBoundingClientRect();
    const x = event.clientX - rect.left;
    const y = event.clientY - rect.top;
    if (x < LABEL_W || y < HEAD_H) return null;
    const k = Math.floor((x - LABEL_W + this.scroller.scrollLeft) / this.cell);
    const r = Math.floor((y - HEAD_H + this.scroller.scrollTop) / ROW_H);
    if (k < 0 || k >= this.data.frames.length || r < 0 || r >= this.data.tracks.length) return null;
    return { k, r };
  }

  describe(event) {
    const hit = this.at(event);
    if (!hit) { this.hover.textContent = ''; return; }
    const track = this.data.tracks[hit.r];
    const state = NAMES[track.cells[hit.k]];
    this.hover.textContent = `track ${track.track_id} (${track.label ?? 'no label'}), frame ${this.data.frames[hit.k]}`
      + `${state ? `: ${state}` : ''}`;
  }

  pick(event) {
    const hit = this.at(event);
    if (!hit) return;
    const track = this.data.tracks[hit.r];
    this.close();
    this.onPick(this.data.frames[hit.k], track.track_id);
  }
}
