// Opening a frame: the address names it, and a frame nobody saved starts from the previous frame's
// boxes, tracked (the seed's behaviour).  N and P step through the recording.

export class FrameNavigator {
  constructor({ editor, viewer, tracking, status, timings }) {
    Object.assign(this, { editor, viewer, tracking, status, timings });
  }

  async open(seq, frame) {
    const { editor, status } = this;
    try {
      if (!(await editor.open(seq, frame))) return;
      this.timings.frameLoaded = performance.now();
      // The address names the frame: a reload comes back here, a link opens it.
      window.history.replaceState(null, '', `?seq=${encodeURIComponent(seq)}&frame=${encodeURIComponent(frame)}`);
      const previous = editor.neighbour(-1);
      if (editor.sequence.kind === 'sequence' && editor.boxes.length === 0 && editor.revision === 0 && previous
          && editor.sequence.revisions[previous] > 0) {
        await this.tracking.track();
      }
      // Once this frame is done with (tracked into): the next one, for N.
      if (editor.seq === seq && editor.frame === frame) editor.fetchAhead();
    } catch (error) {
      status(`Could not open ${seq}/${frame}: ${error.message}`, 'error', 0);
    }
  }

  async go(step) {
    const { editor, timings, viewer } = this;
    const frame = editor.neighbour(step);
    if (!frame) { this.status(step > 0 ? 'This is the last frame.' : 'This is the first frame.', 'warn'); return; }
    const started = performance.now();
    timings.stepDrawn = null;
    await this.open(editor.seq, frame);
    if (editor.frame === frame) { // N/P: from the key to the frame drawn with its (tracked) boxes
      viewer.addEventListener('rendered', () => { timings.stepDrawn = performance.now() - started; }, { once: true });
      viewer.requestRender();
    }
  }
}
