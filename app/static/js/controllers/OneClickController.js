// Machine-made boxes in a frame: one-click (hold `a` and click a point) and "propose all" (a box
// for every object of the frame, one undoable step).

import { ApiError } from '../api.js';
import { AddBoxCommand } from '../commands/AddBoxCommand.js';
import { SetBoxesCommand } from '../commands/SetBoxesCommand.js';

// Whether box b holds point p ([x, y, z], the LiDAR frame): its footprint turned by its yaw, its height.
function holds(b, p) {
  const dx = p[0] - b.center[0];
  const dy = p[1] - b.center[1];
  const c = Math.cos(b.yaw);
  const s = Math.sin(b.yaw);
  return Math.abs(c * dx + s * dy) <= b.size[0] / 2 && Math.abs(-s * dx + c * dy) <= b.size[1] / 2
    && Math.abs(p[2] - b.center[2]) <= b.size[2] / 2;
}

export class OneClickController {
  constructor({ editor, viewer, api, status, timings }) {
    Object.assign(this, { editor, viewer, api, status, timings });
    this.armed = false; // `a` held
    this.proposing = false;
    viewer.addEventListener('pointclick', (e) => this.click(e.detail));
    window.addEventListener('keyup', (event) => { if (event.key === 'a' || event.key === 'A') this.armed = false; });
    window.addEventListener('blur', () => { this.armed = false; });
  }

  async click({ clientX, clientY, boxId }) {
    const { editor, viewer, status, timings } = this;
    if (!this.armed) {
      editor.select(boxId);
      return;
    }
    const picked = viewer.pickPoint(clientX, clientY);
    if (!picked) {
      status('No point under the cursor: click a point of the object.', 'warn');
      return;
    }
    // A point inside a box already there is that object: answered here, no request.
    const holding = editor.boxes.find((b) => holds(b, picked.point));
    if (holding) {
      editor.select(holding.id);
      status('This object already has a box: selected it (no second box added).', 'warn');
      return;
    }
    const started = performance.now();
    const [x, y] = picked.point;
    const near = editor.boxes.filter((b) => Math.hypot(b.center[0] - x, b.center[1] - y) <= editor.clickReach);
    try {
      const result = await this.api.oneclick(editor.seq, editor.frame, picked.point, near);
      if (result.duplicate_of) {
        editor.select(result.duplicate_of);
        status('This object already has a box: selected it (no second box added).', 'warn');
        return;
      }
      viewer.addEventListener('rendered', () => { timings.oneClickDrawn = performance.now() - started; }, { once: true });
      editor.execute(new AddBoxCommand(editor, result.box));
      timings.oneClickAnswered = performance.now() - started;
      const how = result.box.attributes?.proposal === 'size' ? `, labelled ${result.label} from its size: check it`
        : (result.label ? `, ${result.label} from the camera` : '');
      status(`Box added (${result.point_count} points${how})`);
    } catch (error) {
      const place = error instanceof ApiError && error.status === 422 ? error.body.place : null;
      if (place) {
        // After "a wall or a building" the offer is for the case it is wrong: a truck against a wall.
        const offer = error.body.place_reason === 'oversized' ? `a truck against it? place a ${place.label} box`
          : `place a ${place.label} box here`;
        status(`No object there: ${error.message}.`, 'warn', 15000, {
          label: offer,
          run: () => { editor.execute(new AddBoxCommand(editor, place)); status(`${place.label} box placed: adjust it to the object.`); },
        });
      } else if (error instanceof ApiError && error.status === 422) status(`No object there: ${error.message}`, 'warn');
      else status(`One-click failed: ${error.message}`, 'error');
    }
  }

  async proposeAll() {
    const { editor, status } = this;
    if (this.proposing || !editor.frame) return;
    this.proposing = true;
    try {
      // Saved first: what was deleted here is remembered by the server and not proposed again.
      if (editor.dirty && !(await editor.save())) return;
      status('Proposing boxes for the whole frame…', 'info', 0);
      const result = await this.api.propose(editor.seq, editor.frame, editor.boxes);
      if (result.boxes.length && !editor.execute(new SetBoxesCommand(editor, [...editor.boxes, ...result.boxes], 'Propose all'))) {
        return; // refused: the guard said why
      }
      const unsure = result.boxes.filter((b) => b.attributes.score < editor.sureScore).length;
      const kept = result.deleted_places ? `, ${result.deleted_places} left out where boxes were deleted` : '';
      status(`${result.boxes.length} box(es) proposed${unsure ? `, ${unsure} unsure (dim)` : ''}${kept}`
        + `${result.camera ? ', with the camera\'s masks' : ', from the points alone'}: check them (Ctrl+Z takes them back).`,
      'info', 8000);
    } catch (error) {
      status(`Proposals failed: ${error.message}`, 'error');
    } finally {
      this.proposing = false;
    }
  }
}
