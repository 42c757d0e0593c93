// What the page shows around the view as the editor changes: the frame's name, its point count, the
// unsaved mark and the tab's title, the hint on an empty frame, the boxes drawn, and the status
// line's word on drawing and on the reference labels.

export class PageChrome {
  constructor({ editor, viewer, draw, reference, status, timings }) {
    const $ = (selector) => document.querySelector(selector);
    // The hint on an empty frame, until its first box exists.
    const hint = () => { $('#viewer .canvas-hint').hidden = !editor.frame || editor.boxes.length > 0; };
    editor.addEventListener('loading', (e) => status(`Loading ${e.detail.frame}…`, 'info', 0));
    editor.addEventListener('frameLoaded', () => {
      viewer.setPoints(editor.points, editor.ground);
      $('#pointcount').textContent = `${viewer.count.toLocaleString('en')} points`;
      $('#frame-name').textContent = `${editor.seq} / ${editor.frame}`;
      $('#frame-name').title = $('#frame-name').textContent; // the whole name, where the header shortens it
      status('');
      viewer.addEventListener('rendered', () => { timings.firstRender = performance.now(); }, { once: true });
    });
    editor.addEventListener('boxesChanged', () => { viewer.setBoxes(editor.boxes, editor.selectedId); hint(); });
    editor.addEventListener('selectionChanged', () => viewer.setBoxes(editor.boxes, editor.selectedId));
    editor.addEventListener('dirtyChanged', () => {
      $('#dirty').hidden = !editor.dirty;
      document.title = `${editor.dirty ? '● ' : ''}latte: ${editor.frame ?? ''}`;
    });
    draw.addEventListener('changed', (e) => {
      if (e.detail.active) status(`Draw a ${draw.label} box: drag a rectangle on the ground (or click for its usual size) · D or Esc cancels`, 'info', 0);
      else status('');
    });
    draw.addEventListener('placed', (e) => status(`${e.detail.box.label} box drawn (${e.detail.box.size.map((v) => v.toFixed(1)).join(' x ')} m).`));
    draw.addEventListener('failed', (e) => status(`Could not place the box: ${e.detail.error.message}`, 'error'));
    reference.addEventListener('imported', (e) => status(e.detail.added ? `${e.detail.added} reference label(s) added as boxes.` : 'Every reference label is already a box here.'));
    window.addEventListener('beforeunload', (event) => {
      if (editor.dirty) { event.preventDefault(); event.returnValue = ''; }
    });
  }
}
