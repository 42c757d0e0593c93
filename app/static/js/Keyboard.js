// The page's keys: the shortcut table (keymap.js) says which key runs which action; the box edits
// (move, turn, resize) are here, the page's own actions (Delete's among them: the object table's) are given.  A field being typed
// into keeps its keys; a dialog on top takes only Escape.

import { SetBoxCommand } from './commands/SetBoxCommand.js';
import { KEY_ACTIONS } from './keymap.js';

// Arrow keys move in the LiDAR frame: up is +x (ahead), left is +y.
const move = (dx, dy) => (b) => ({ center: [b.center[0] + dx, b.center[1] + dy, b.center[2]] });
const resize = (axis, delta) => (b) => {
  const size = [...b.size];
  size[axis] = Math.max(0.1, size[axis] + delta);
  return { size };
};
const rotate = (delta) => (b) => ({ yaw: Math.atan2(Math.sin(b.yaw + delta), Math.cos(b.yaw + delta)) });

export class Keyboard {
  // dialogOpen(): whether a dialog is on top; arm(): `a` went down (one-click's); save(): Ctrl+S;
  // actions: the page's actions by the keymap's names (copy and paste: Ctrl+C and Ctrl+V).
  constructor({ editor, dialogOpen, arm, save, actions }) {
    Object.assign(this, { editor, dialogOpen, arm, save, actions });
    window.addEventListener('keydown', (event) => this.down(event));
  }

  nudge(changesFor, key) {
    const box = this.editor.selected;
    if (!box) return;
    this.editor.execute(new SetBoxCommand(this.editor, box.id, changesFor(box), `key-${key}-${box.id}`));
  }

  edits(event) {
    const step = event.shiftKey ? 0.5 : 0.1;
    const turn = ((event.shiftKey ? 5 : 1) * Math.PI) / 180;
    return {
      moveAhead: () => this.nudge(move(step, 0), 'move'),
      moveBack: () => this.nudge(move(-step, 0), 'move'),
      moveLeft: () => this.nudge(move(0, step), 'move'),
      moveRight: () => this.nudge(move(0, -step), 'move'),
      turnLeft: () => this.nudge(rotate(turn), 'rotate'),
      turnRight: () => this.nudge(rotate(-turn), 'rotate'),
      longer: () => this.nudge(resize(0, 0.05), 'size'),
      shorter: () => this.nudge(resize(0, -0.05), 'size'),
      wider: () => this.nudge(resize(1, 0.05), 'size'),
      narrower: () => this.nudge(resize(1, -0.05), 'size'),
      taller: () => this.nudge(resize(2, 0.05), 'size'),
      lower: () => this.nudge(resize(2, -0.05), 'size'),
    };
  }

  down(event) {
    const key = event.key;
    // A focused menu takes only its own keys (arrows, Enter, space, Tab); a letter is a shortcut, never a
    // pick (V verified, it did not choose "Van"): the menu lets go of the keys and the shortcut runs.
    const menu = event.target.closest('select');
    if (menu && !['ArrowUp', 'ArrowDown', 'Enter', ' ', 'Tab', 'Home', 'End'].includes(key) && !event.ctrlKey) {
      event.preventDefault();
      menu.blur();
    } else if (event.target.closest('input:not([type=checkbox]):not([type=radio]), select, textarea')) {
      return; // typing into a field is not a shortcut (Enter or Escape there hands the keys back)
    }
    if (key === 'Enter' && event.target.closest('button')) return; // Enter on a button presses it
    if (this.dialogOpen() && key !== 'Escape') return; // a dialog is on top: Escape closes it
    const ctrl = event.ctrlKey || event.metaKey;
    if (key === 'a' || key === 'A') { this.arm(); return; }
    if (ctrl && key.toLowerCase() === 'z') { event.preventDefault(); this.editor.undoOrRedo(event.shiftKey); return; }
    if (ctrl && key.toLowerCase() === 's') { event.preventDefault(); this.save(); return; }
    const clip = ctrl && !event.shiftKey && !event.altKey && { c: 'copy', v: 'paste' }[key.toLowerCase()];
    if (clip && window.getSelection()?.isCollapsed !== false) { event.preventDefault(); this.actions[clip](); return; }
    if (ctrl) return;
    if (/^[0-9]$/.test(key) && !event.altKey && this.actions.digit?.(key)) { event.preventDefault(); return; }
    const name = KEY_ACTIONS.get(key) ?? KEY_ACTIONS.get(key.length === 1 ? key.toLowerCase() : key);
    const action = this.actions[name] ?? this.edits(event)[name];
    if (action) { event.preventDefault(); action(); }
  }
}
