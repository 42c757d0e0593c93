// Alt+drag in the 3D view (from above, Home, it is the top view): a rectangle that selects the boxes
// whose centres it holds, as the object table's selection (delete, relabel or verify them at once).

export class SelectRect {
  // onSelect(ids): the boxes inside, in the frame's order.
  constructor(viewer, editor, onSelect) {
    Object.assign(this, { viewer, editor, onSelect });
    this.start = null;
    this.frame = document.createElement('div');
    this.frame.className = 'select-rect';
    this.frame.hidden = true;
    viewer.container.append(this.frame);
    const canvas = viewer.renderer.domElement;
    canvas.addEventListener('pointerdown', (event) => {
      if (event.button !== 0 || !event.altKey || viewer.drawing) return;
      this.start = { x: event.clientX, y: event.clientY };
      viewer.controls.enabled = false; // the view stays put while the rectangle is drawn
      canvas.setPointerCapture(event.pointerId);
      this.show(event);
    });
    canvas.addEventListener('pointermove', (event) => { if (this.start) this.show(event); });
    canvas.addEventListener('pointerup', (event) => this.end(event));
  }

  rect(event) {
    return { left: Math.min(this.start.x, event.clientX), right: Math.max(this.start.x, event.clientX),
      top: Math.min(this.start.y, event.clientY), bottom: Math.max(this.start.y, event.clientY) };
  }

  show(event) {
    const r = this.rect(event);
    const at = this.viewer.container.getBoundingClientRect();
    Object.assign(this.frame.style, { left: `${r.left - at.left}px`, top: `${r.top - at.top}px`,
      width: `${r.right - r.left}px`, height: `${r.bottom - r.top}px` });
    this.frame.hidden = false;
  }

  end(event) {
    if (!this.start) return;
    const r = this.rect(event);
    this.start = null;
    this.frame.hidden = true;
    this.viewer.controls.enabled = true;
    const inside = this.editor.boxes.filter((b) => {
      const p = this.viewer.projectToScreen(b.center);
      return p.x >= r.left && p.x <= r.right && p.y >= r.top && p.y <= r.bottom;
    });
    this.onSelect(inside.map((b) => b.id));
  }
}
