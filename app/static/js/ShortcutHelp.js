// The `?` overlay: every keyboard shortcut of the page.

export const SHORTCUTS = [
  ['a + click', 'one-click box on the object under the cursor'],
  ['click a box', 'select it (a second a-click on a boxed object selects its box too)'],
  ['D', 'draw a box by hand: drag a rectangle on the ground (3D view or the top side view); a click places the class\'s usual size'],
  ['V', 'mark the selected box verified, or not ("accept all" verifies the whole frame)'],
  ['drag a handle', 'resize a face (red: length, green: width, blue: height), rotate (yellow), move (white)'],
  ['arrow keys', 'move the selected box 0.1 m (Shift: 0.5 m) in x / y'],
  ['Q / E', 'rotate the selected box 1° (Shift: 5°)'],
  ['R / F', 'longer / shorter (0.05 m)'],
  ['T / G', 'wider / narrower'],
  ['Y / H', 'taller / lower'],
  ['Delete', 'delete the selected box'],
  ['Ctrl+Z / Ctrl+Shift+Z', 'undo / redo'],
  ['Ctrl+S', 'save this frame'],
  ['N / B (or PageDown / PageUp)', 'next / previous frame (saves first; an empty frame is tracked from the previous one)'],
  ['P', 'track the previous frame\'s boxes into this one'],
  ['Z', 'frame the selected box in the view'],
  ['X', 'show or hide the ground points'],
  ['C', 'colour by height or reflectance (the colour menu has fusion instances too)'],
  ['Escape', 'stop drawing, clear the selection, close this help'],
  ['?', 'this help'],
];

export class ShortcutHelp {
  constructor(element) {
    this.element = element;
    const list = element.querySelector('dl');
    for (const [keys, what] of SHORTCUTS) {
      const dt = document.createElement('dt');
      dt.textContent = keys;
      const dd = document.createElement('dd');
      dd.textContent = what;
      list.append(dt, dd);
    }
    element.addEventListener('click', () => this.toggle(false));
  }

  toggle(show = this.element.hidden) { this.element.hidden = !show; }
}
