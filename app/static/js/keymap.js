// Every shortcut of the page, written once: the help's rows and the keys they bind.  `keys`
// maps KeyboardEvent.key (lower case for letters) to the name of an action main.js defines;
// rows without keys are mouse gestures, listed for the help only.

export const SHORTCUTS = [
  { label: 'a + click', help: 'one-click box on the object under the cursor', keys: {} },
  { label: 'click a box', help: 'select it (a second a-click on a boxed object selects its box too)', keys: {} },
  { label: 'Ctrl / Shift + click rows', help: 'select several boxes in the object table (one more / a run of them) to delete, relabel or verify at once; its headers sort, its range fields filter', keys: {} },
  { label: 'Alt + drag', help: 'a rectangle in the view (Home: from above) selects the boxes inside it, as the table\'s selection', keys: {} },
  { label: 'drag a handle', help: 'resize a face (red: length, green: width, blue: height), rotate (yellow), move (white)', keys: {} },
  { label: 'D', help: 'draw a box by hand: drag a rectangle on the ground (3D view or the top side view); a click places the class\'s usual size', keys: { d: 'draw' } },
  { label: 'O', help: 'propose a box for every object of the frame (one undo step; dim boxes are the unsure ones)', keys: { o: 'propose' } },
  { label: 'V', help: 'mark the selected box verified, or not ("accept all" verifies the whole frame)', keys: { v: 'verify' } },
  { label: 'U', help: 'next unverified box of the recording (this frame first, then the frames after it)', keys: { u: 'nextUnverified' } },
  { label: 'Enter', help: 'accept the selected box (verified) and go on to the next unverified one', keys: { Enter: 'accept' } },
  { label: 'arrow keys', help: 'move the selected box 0.1 m (Shift: 0.5 m) in x / y', keys: { ArrowUp: 'moveAhead', ArrowDown: 'moveBack', ArrowLeft: 'moveLeft', ArrowRight: 'moveRight' } },
  { label: 'Q / E', help: 'rotate the selected box 1° (Shift: 5°)', keys: { q: 'turnLeft', e: 'turnRight' } },
  { label: 'F', help: 'flip the selected box: turn it 180° to face the other way (in a recording, the track\'s unverified boxes after this frame too)', keys: { f: 'flip' } },
  { label: 'R / Shift+R', help: 'longer / shorter (0.05 m)', keys: { r: 'longer', R: 'shorter' } },
  { label: 'T / G', help: 'wider / narrower', keys: { t: 'wider', g: 'narrower' } },
  { label: 'Y / H', help: 'taller / lower', keys: { y: 'taller', h: 'lower' } },
  { label: 'Delete', help: 'delete the selected box (the rows selected in the object table, where there are)', keys: { Delete: 'remove', Backspace: 'remove' } },
  { label: 'Ctrl+Z / Ctrl+Shift+Z', help: 'undo / redo (in the numeric fields too)', keys: {} },
  { label: 'Ctrl+S', help: 'save this frame', keys: {} },
  { label: 'Ctrl+C / Ctrl+V', help: 'copy the selected box (none selected: every box of the frame) / paste into the frame shown, one undo step (unverified; a parked car keeps its track)', keys: {} },
  { label: 'N / B (or PageDown / PageUp)', help: 'next / previous frame (saves first; an empty frame is tracked from the previous one)', keys: { n: 'next', b: 'previous', PageDown: 'next', PageUp: 'previous' } },
  { label: 'P', help: 'track the previous frame\'s boxes into this one', keys: { p: 'track' } },
  { label: 'I', help: 'interpolate the selected box\'s track: fill the frames between its keyframes (saved, unverified)', keys: { i: 'interpolate' } },
  { label: 'Z', help: 'look at the selected box from the sensor\'s side', keys: { z: 'frameBox' } },
  { label: 'Home', help: 'the view from straight above the sensor (the wheel zooms from 1 m to 600 m)', keys: { Home: 'topView' } },
  { label: 'K', help: 'show the camera image large over the 3D view, or back in its panel (Escape too); a click on a box in the image selects it', keys: { k: 'enlargeCamera' } },
  { label: 'L', help: 'paint point labels: colour the points by class, drag paints the class picked (the front surface; Shift+drag through), Ctrl+drag a lasso paints all inside it, Alt+click fills a cluster; each stroke one undo step', keys: { l: 'paintLabels' } },
  { label: '0-9 (painting)', help: 'type a class\'s id to paint with it: 40 road, 48 sidewalk, 50 building, 70 vegetation, 80 pole (the menu lists them)', keys: {} },
  { label: 'W', help: 'paint the static world: the stretch of the drive around this frame, its scans aggregated through the poses (a point a 10 cm voxel; boxes\' points left out); each scan takes the label of where its points lie; Ctrl+S saves it, W goes back to the scan', keys: { w: 'paintWorld' } },
  { label: 'X', help: 'show or hide the ground points', keys: { x: 'toggleGround' } },
  { label: 'C', help: 'colour by height or reflectance (the colour menu has fusion instances too)', keys: { c: 'toggleColour' } },
  { label: 'Escape', help: 'stop drawing, shrink the camera image, clear the selection, close this help', keys: { Escape: 'escape' } },
  { label: '?', help: 'this help', keys: { '?': 'help' } },
];

// KeyboardEvent.key -> action name: a key as typed first (Shift+R is "R"), then lower-cased.
export const KEY_ACTIONS = new Map(SHORTCUTS.flatMap((row) => Object.entries(row.keys)));
