// Wires the page: state, views, panels, keyboard and mouse.  No logic of its own beyond that.

import { Api, ApiError } from './api.js';
import { BoxForm } from './BoxForm.js';
import { CameraPanel } from './CameraPanel.js';
import { AddBoxCommand } from './commands/AddBoxCommand.js';
import { DrawTool } from './DrawTool.js';
import { RemoveBoxCommand } from './commands/RemoveBoxCommand.js';
import { SetBoxCommand } from './commands/SetBoxCommand.js';
import { SetBoxesCommand } from './commands/SetBoxesCommand.js';
import { Editor } from './Editor.js';
import { KEY_ACTIONS } from './keymap.js';
import { FramePanel } from './FramePanel.js';
import { HandleDrag } from './HandleDrag.js';
import { ObjectTable, shortId } from './ObjectTable.js';
import { ReferencePanel } from './ReferencePanel.js';
import { ReviewPanel } from './ReviewPanel.js';
import { ShortcutHelp } from './ShortcutHelp.js';
import { AskName } from './AskName.js';
import { SideViews } from './SideViews.js';
import { Viewer } from './Viewer.js';

const $ = (selector) => document.querySelector(selector);
const timings = { start: performance.now() };
const api = new Api();
const editor = new Editor(api);
// Ask for the recordings, and for the frame the URL names, before the views are built.
const params = new URLSearchParams(location.search);
const listing = editor.loadSequences();
if (params.get('seq') && params.get('frame')) editor.prefetch(params.get('seq'), params.get('frame'));
const viewer = new Viewer($('#viewer'));
const help = new ShortcutHelp($('#help'));
const table = new ObjectTable($('#objects'), editor, viewer);
const reference = new ReferencePanel($('#objects'), editor, viewer);
const camera = new CameraPanel($('#camera'), editor);
const sideViews = new SideViews($('#sideviews'), editor, viewer);
const draw = new DrawTool(editor, viewer, $('#draw'), $('#draw-class'));
sideViews.drawTool = draw;
new BoxForm($('#boxform'), editor, $('.form-error'));
new HandleDrag(viewer, editor);
const frames = new FramePanel($('#frames'), editor, (seq, frame) => open(seq, frame));
const review = new ReviewPanel($('#review'), editor, api, (frame, trackId) => openTrackBox(frame, trackId));
window.latte = { editor, viewer, sideViews, draw, review, timings };

// The status line; `action` ({label, run}) adds one button to it (a refused one-click's offer).
let statusTimer = null;
function status(text, kind = 'info', ms = 4000, action = null) {
  const el = $('#status');
  const button = el.querySelector('.action');
  el.querySelector('.text').textContent = text;
  el.className = kind;
  button.hidden = !action;
  button.textContent = action ? action.label : '';
  button.onclick = action ? () => { button.hidden = true; action.run(); } : null;
  clearTimeout(statusTimer);
  if (ms) statusTimer = setTimeout(() => status('', '', 0), ms);
}

function showConflict(error) {
  const detail = error.message.trim();
  $('#conflict .detail').textContent = /[.!?]$/.test(detail) ? detail : `${detail}.`;
  $('#conflict').hidden = false;
}

// The hint on an empty frame, until its first box exists.
function updateHint() { $('#viewer .canvas-hint').hidden = !editor.frame || editor.boxes.length > 0; }

async function open(seq, frame) {
  try {
    const opened = await editor.open(seq, frame);
    if (!opened) return;
    timings.frameLoaded = performance.now();
    // The address names the frame: a reload comes back here, a link opens it.
    history.replaceState(null, '', `?seq=${encodeURIComponent(seq)}&frame=${encodeURIComponent(frame)}`);
    // The seed's behaviour: a frame with no boxes starts from the previous frame's, tracked.
    const previous = editor.neighbour(-1);
    if (editor.sequence.kind === 'sequence' && editor.boxes.length === 0 && editor.revision === 0 && previous
        && editor.sequence.revisions[previous] > 0) {
      await track();
    }
  } catch (error) {
    status(`Could not open ${seq}/${frame}: ${error.message}`, 'error', 0);
  }
}

// Carry the previous frame's saved boxes into this one (its own boxes are kept and matched).
async function track() {
  if (editor.sequence?.kind !== 'sequence') {
    status('These are unrelated frames (a frame set, not a recording): nothing is tracked between them.', 'warn');
    return;
  }
  const previous = editor.neighbour(-1);
  if (!previous) { status('The first frame has no previous frame to track from.', 'warn'); return; }
  if (editor.dirty && !(await editor.save())) return;
  try {
    const result = await api.propagate(editor.seq, previous, editor.frame, $('#propose-new').checked);
    editor.execute(new SetBoxesCommand(editor, result.boxes, 'Track from previous frame'));
    const parts = [`${result.refound} re-found`, `${result.predicted} predicted (check them)`];
    if (result.new) parts.push(`${result.new} new object(s) proposed`);
    if (result.hidden?.length) parts.push(`${result.hidden.length} hidden here (no points; looked for next frame)`);
    if (result.associated) parts.push(`${result.associated} matched to boxes here`);
    if (result.merged) parts.push(`${result.merged} met a box of another track here (kept, no second box)`);
    status(`Tracked from ${previous}: ${parts.join(', ')}.`, 'info', 8000);
  } catch (error) {
    status(`Tracking failed: ${error.message}`, 'error');
  }
}

async function save() {
  try {
    if (await editor.save()) status(`Saved ${editor.frame} (revision ${editor.revision})`);
  } catch (error) {
    status(`Save failed: ${error.message}. Your edits are still here.`, 'error', 0);
  }
}

editor.addEventListener('conflict', (e) => showConflict(e.detail.error));
editor.addEventListener('loading', (e) => status(`Loading ${e.detail.frame}…`, 'info', 0));
editor.addEventListener('frameLoaded', () => {
  viewer.instances = null;
  if (viewer.colourMode === 'instance') { viewer.colourMode = 'height'; $('#colour').value = 'height'; }
  viewer.setPoints(editor.points, editor.ground);
  $('#conflict').hidden = true;
  $('#pointcount').textContent = `${viewer.count.toLocaleString('en')} points`;
  $('#frame-name').textContent = `${editor.seq} / ${editor.frame}`;
  $('#frame-name').title = $('#frame-name').textContent; // the whole name, where the header shortens it
  status('');
  viewer.addEventListener('rendered', () => { timings.firstRender = performance.now(); }, { once: true });
});
editor.addEventListener('boxesChanged', () => { viewer.setBoxes(editor.boxes, editor.selectedId); updateHint(); });
editor.addEventListener('selectionChanged', () => viewer.setBoxes(editor.boxes, editor.selectedId));
editor.addEventListener('dirtyChanged', () => {
  $('#dirty').hidden = !editor.dirty;
  document.title = `${editor.dirty ? '● ' : ''}latte: ${editor.frame ?? ''}`;
});

// One-click: hold `a` and click a point.
let aHeld = false;
viewer.addEventListener('pointclick', async (e) => {
  const { clientX, clientY, boxId } = e.detail;
  if (!aHeld) {
    editor.select(boxId);
    return;
  }
  const picked = viewer.pickPoint(clientX, clientY);
  if (!picked) {
    status('No point under the cursor: click a point of the object.', 'warn');
    return;
  }
  const started = performance.now();
  try {
    const result = await api.oneclick(editor.seq, editor.frame, picked.point, editor.boxes);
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
    status(`Box added (${result.point_indices.length} points${how})`);
  } catch (error) {
    const place = error instanceof ApiError && error.status === 422 ? error.body.place : null;
    if (place) {
      status(`No object there: ${error.message}.`, 'warn', 15000, {
        label: `place a ${place.label} box here`,
        run: () => { editor.execute(new AddBoxCommand(editor, place)); status(`${place.label} box placed: adjust it to the object.`); },
      });
    } else if (error instanceof ApiError && error.status === 422) status(`No object there: ${error.message}`, 'warn');
    else status(`One-click failed: ${error.message}`, 'error');
  }
});

draw.addEventListener('changed', (e) => {
  if (e.detail.active) status(`Draw a ${draw.label} box: drag a rectangle on the ground (or click for its usual size) · D or Esc cancels`, 'info', 0);
  else status('');
});
draw.addEventListener('placed', (e) => status(`${e.detail.box.label} box drawn (${e.detail.box.size.map((v) => v.toFixed(1)).join(' x ')} m).`));
draw.addEventListener('failed', (e) => status(`Could not place the box: ${e.detail.error.message}`, 'error'));
reference.addEventListener('imported', (e) => status(e.detail.added ? `${e.detail.added} reference label(s) added as boxes.` : 'Every reference label is already a box here.'));

// Proposals for every object of the frame, added as one undoable step.
let proposing = false;
async function proposeAll() {
  if (proposing || !editor.frame) return;
  proposing = true;
  status('Proposing boxes for the whole frame…', 'info', 0);
  try {
    const result = await api.propose(editor.seq, editor.frame, editor.boxes);
    if (result.boxes.length) {
      editor.execute(new SetBoxesCommand(editor, [...editor.boxes, ...result.boxes], 'Propose all'));
    }
    const unsure = result.boxes.filter((b) => b.attributes.score < editor.sureScore).length;
    status(`${result.boxes.length} box(es) proposed${unsure ? `, ${unsure} unsure (dim)` : ''}`
      + `${result.camera ? ', with the camera\'s masks' : ', from the points alone'}: check them (Ctrl+Z takes them back).`,
    'info', 8000);
  } catch (error) {
    status(`Proposals failed: ${error.message}`, 'error');
  } finally {
    proposing = false;
  }
}

// Fill the frames between the selected box's track's keyframes (saved, unverified: check them).
async function interpolateTrack() {
  if (editor.sequence?.kind !== 'sequence') {
    status('These are unrelated frames (a frame set, not a recording): nothing lies between them.', 'warn');
    return;
  }
  const box = editor.selected;
  if (!box || box.track_id === null || box.track_id === undefined) {
    status('Select a box of the track to interpolate (a track needs boxes in two frames).', 'warn');
    return;
  }
  if (editor.dirty && !(await editor.save())) return;
  try {
    let result = null;
    for (let tries = 0; !result; tries++) {
      try {
        result = await api.interpolate(editor.seq, box.track_id, true);
      } catch (error) {
        // Without OXTS the sensor's poses come from odometry, computed once in the background.
        if (error.error !== 'poses_computing' || tries > 120) throw error;
        status(`${error.message.split(':')[0]}…`, 'info', 0);
        await new Promise((resolve) => setTimeout(resolve, 1000));
      }
    }
    const made = Object.keys(result.boxes).length;
    const kept = made - result.written.length;
    await editor.loadSequences(); // the frame list shows the frames now saved
    status(`Track ${box.track_id}: ${result.written.length} frame(s) filled between ${result.keyframes.join(', ')}`
      + `${kept ? ` (${kept} kept: a verified box is there)` : ''}; they are unverified, check them.`, 'info', 10000);
  } catch (error) {
    status(`Interpolation failed: ${error.message}`, 'error', 8000);
  }
}

// F: the selected box faces the other way (one undo step).  In a recording the tracker carried that
// heading on: the track's unverified boxes in the later frames are turned too (saved there at once).
async function flip() {
  const box = editor.selected;
  if (!box) { status('Select a box to flip.', 'warn'); return; }
  const yaw = Math.atan2(Math.sin(box.yaw + Math.PI), Math.cos(box.yaw + Math.PI));
  const command = new SetBoxCommand(editor, box.id, { yaw });
  command.name = 'Flip box';
  editor.execute(command);
  if (editor.sequence?.kind !== 'sequence' || box.track_id === null || box.track_id === undefined) {
    status(`${shortId(box.id)} flipped: it faces the other way.`);
    return;
  }
  try {
    const { written } = await api.flipTrack(editor.seq, box.track_id, editor.frame);
    if (written.length) await editor.loadSequences();
    status(`${shortId(box.id)} flipped${written.length ? `, and track ${box.track_id}'s unverified boxes in ${written.length} later frame(s) (saved)` : ''}.`);
  } catch (error) {
    status(`Flipped here; the later frames were not: ${error.message}`, 'error', 8000);
  }
}

// Carry this frame's tracks through the next frames, each saved as it is reached.
async function trackThrough(count = 10) {
  if (editor.sequence?.kind !== 'sequence') {
    status('These are unrelated frames (a frame set, not a recording): nothing is tracked between them.', 'warn');
    return;
  }
  if (editor.dirty && !(await editor.save())) return;
  status(`Tracking through the next ${count} frames…`, 'info', 0);
  try {
    // The server runs it as a job: its progress here, with a way to stop it (frames done stay saved).
    const progress = (done, total, job) => status(`Tracking through the next ${count} frames… ${done} of ${total}`,
      'info', 0, { label: 'cancel', run: () => api.cancelJob(job) });
    const result = await api.trackThrough(editor.seq, editor.frame, count, false, progress);
    await editor.loadSequences(); // the frame list shows the frames now saved
    const lost = Object.entries(result.lost).map(([track, frame]) => `${track} at ${frame}`);
    status(`${result.cancelled ? 'Cancelled: t' : 'T'}racked through ${result.frames.length} frame(s)`
      + `${lost.length ? `; lost: track ${lost.join(', ')}` : ''}`
      + `${result.notes.length ? ` (${result.notes.join('; ')})` : ''}. The boxes are unverified: check them.`,
    lost.length ? 'warn' : 'info', 12000);
  } catch (error) {
    status(`Tracking failed: ${error.message}`, 'error', 8000);
  }
}

// Select a box and bring it into view.
function show(box) {
  editor.select(box.id);
  viewer.frameBox(box);
}

// From the overview: open the frame and select the track's box there (if it has one).
async function openTrackBox(frame, trackId) {
  if (frame !== editor.frame) await open(editor.seq, frame);
  if (editor.frame !== frame) return; // the switch failed (a save conflict): said already
  const box = editor.boxes.find((b) => b.track_id === trackId);
  if (box) show(box);
  else status(`Track ${trackId} has no box in ${frame}.`, 'warn');
}

// U: the next unverified box: after the selected one in this frame, then in the frames after
// this one (saved boxes), wrapping round to the start of the recording.
async function nextUnverified() {
  const after = editor.boxes.slice(editor.boxes.findIndex((b) => b.id === editor.selectedId) + 1);
  const here = after.find((b) => !b.verified);
  if (here) { show(here); status(`Unverified: ${here.label ?? 'no label'} ${shortId(here.id)} (Enter accepts it).`); return; }
  if (editor.dirty && !(await editor.save())) return;
  let overview;
  try {
    overview = await api.review(editor.seq);
  } catch (error) {
    status(`Could not read the recording's boxes: ${error.message}`, 'error', 8000);
    return;
  }
  const list = editor.sequence.frames;
  const k = list.indexOf(editor.frame);
  const order = [...list.slice(k + 1), ...list.slice(0, k + 1)];
  const frame = order.find((f) => overview.unverified[f]?.length);
  if (!frame) { status('Every box of this recording is verified.', 'info', 6000); return; }
  if (frame !== editor.frame) await open(editor.seq, frame);
  if (editor.frame !== frame) return;
  const box = editor.boxes.find((b) => !b.verified);
  if (box) {
    show(box);
    const left = Object.values(overview.unverified).reduce((n, ids) => n + ids.length, 0);
    status(`Unverified: ${box.label ?? 'no label'} ${shortId(box.id)} in ${frame} (${left} left to check; Enter accepts).`);
  }
}

// Enter: the selected box is right: verified, and on to the next one to check.
async function accept() {
  const box = editor.selected;
  if (box && !box.verified) editor.execute(new SetBoxCommand(editor, box.id, { verified: true }));
  await nextUnverified();
}

// U and Enter one after another, however fast they come (a second Enter acts on the box the
// first one moved to).
let reviewing = Promise.resolve();
function inTurn(step) {
  reviewing = reviewing.then(step, step);
  return reviewing;
}

// The annotator's name, asked once and kept in this browser; every save goes under it.
const annotator = $('#annotator');
function setAnnotator(name) {
  const clean = name.trim();
  api.user = clean || null;
  annotator.classList.toggle('missing', !clean);
  if (clean) localStorage.setItem('latte.user', clean); else localStorage.removeItem('latte.user');
}
annotator.value = localStorage.getItem('latte.user') ?? '';
setAnnotator(annotator.value);
annotator.addEventListener('change', () => { setAnnotator(annotator.value); status(api.user ? `Saving as ${api.user}.` : 'Saving without a name.'); });
annotator.addEventListener('keydown', (event) => { if (event.key === 'Enter') annotator.blur(); }); // the keys are the page's again

// Before the first save of a browser with no name set, the name is asked for once (AskName.js).
const askName = new AskName($('#ask-name'), () => Boolean(api.user), (name) => { annotator.value = name; setAnnotator(name); });
const saveFrame = editor.save.bind(editor);
editor.save = async () => { await askName.once(); return saveFrame(); };

// The frame's revisions: who saved each and when; any old one can be restored as a new revision.
async function openHistory() {
  if (editor.dirty && !(await editor.save())) return;
  let listing;
  try {
    listing = await api.history(editor.seq, editor.frame);
  } catch (error) {
    status(`Could not read the history: ${error.message}`, 'error', 8000);
    return;
  }
  const dialog = $('#history');
  dialog.querySelector('.frame').textContent = `${editor.frame}: ${listing.revisions.length} revision(s)`;
  const rows = [...listing.revisions].reverse().map((r) => {
    const tr = document.createElement('tr');
    tr.classList.toggle('current', r.revision === editor.revision);
    for (const text of [r.revision, r.user ?? '(no name)', r.time ?? '', r.boxes]) {
      const td = document.createElement('td');
      td.textContent = String(text);
      tr.append(td);
    }
    const td = document.createElement('td');
    if (r.revision !== editor.revision) {
      const button = document.createElement('button');
      button.className = 'restore';
      button.textContent = 'restore';
      button.title = `save revision ${r.revision}'s boxes again as revision ${editor.revision + 1}`;
      button.addEventListener('click', () => restoreRevision(r.revision));
      td.append(button);
    }
    tr.append(td);
    return tr;
  });
  if (!rows.length) {
    const tr = document.createElement('tr');
    const td = document.createElement('td');
    td.colSpan = 5;
    td.textContent = 'Nothing saved in this frame yet.';
    tr.append(td);
    rows.push(tr);
  }
  dialog.querySelector('tbody').replaceChildren(...rows);
  dialog.hidden = false;
}

async function restoreRevision(old) {
  try {
    const saved = await api.restore(editor.seq, editor.frame, editor.revision, old);
    $('#history').hidden = true;
    editor.dirty = false;
    await editor.open(editor.seq, editor.frame);
    status(`Revision ${old} restored as revision ${saved.revision}.`);
  } catch (error) {
    status(`Could not restore: ${error.message}`, 'error', 8000);
  }
}
$('#frames .open-history').addEventListener('click', openHistory);
$('#history .close').addEventListener('click', () => { $('#history').hidden = true; });

async function openReview() {
  if (editor.dirty && !(await editor.save())) return; // the overview shows saved boxes
  try {
    await review.open();
  } catch (error) {
    status(`Could not open the overview: ${error.message}`, 'error', 8000);
  }
}

function acceptAll() {
  const n = table.acceptAll();
  status(n ? `${n} box(es) verified (Ctrl+Z undoes).` : 'Every box of this frame is already verified.');
}


function nudge(changesFor, key) {
  const box = editor.selected;
  if (!box) return;
  editor.execute(new SetBoxCommand(editor, box.id, changesFor(box), `key-${key}-${box.id}`));
}

// Arrow keys move in the LiDAR frame: up is +x (ahead), left is +y.
const move = (dx, dy) => (b) => ({ center: [b.center[0] + dx, b.center[1] + dy, b.center[2]] });
const resize = (axis, delta) => (b) => {
  const size = [...b.size];
  size[axis] = Math.max(0.1, size[axis] + delta);
  return { size };
};
const rotate = (delta) => (b) => ({ yaw: Math.atan2(Math.sin(b.yaw + delta), Math.cos(b.yaw + delta)) });

async function go(step) {
  const frame = editor.neighbour(step);
  if (frame) await open(editor.seq, frame);
  else status(step > 0 ? 'This is the last frame.' : 'This is the first frame.', 'warn');
}

window.addEventListener('keydown', (event) => {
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
  const dialogOpen = review.isOpen || !$('#history').hidden || !$('#ask-name').hidden;
  if (dialogOpen && key !== 'Escape') return; // a dialog is on top: Escape closes it
  const ctrl = event.ctrlKey || event.metaKey;
  const step = event.shiftKey ? 0.5 : 0.1;
  const turn = ((event.shiftKey ? 5 : 1) * Math.PI) / 180;
  if (key === 'a' || key === 'A') { aHeld = true; return; }
  if (ctrl && key.toLowerCase() === 'z') { event.preventDefault(); editor.undoOrRedo(event.shiftKey); return; }
  if (ctrl && key.toLowerCase() === 's') { event.preventDefault(); save(); return; }
  if (ctrl) return;
  // The actions the shortcut table (keymap.js) names; the table says which key runs which.
  const actions = {
    help: () => help.toggle(),
    escape: () => {
      help.toggle(false);
      $('#history').hidden = true;
      if (review.isOpen) review.close();
      else if (draw.active) draw.toggle(false);
      else editor.select(null);
    },
    nextUnverified: () => inTurn(nextUnverified),
    accept: () => inTurn(accept),
    draw: () => draw.toggle(),
    propose: () => proposeAll(),
    verify: () => { const box = table.toggleVerified(); if (box) status(`${shortId(box.id)} ${box.verified ? 'no longer verified' : 'verified'}.`); },
    remove: () => editor.selected && editor.execute(new RemoveBoxCommand(editor, editor.selectedId)),
    moveAhead: () => nudge(move(step, 0), 'move'),
    moveBack: () => nudge(move(-step, 0), 'move'),
    moveLeft: () => nudge(move(0, step), 'move'),
    moveRight: () => nudge(move(0, -step), 'move'),
    turnLeft: () => nudge(rotate(turn), 'rotate'),
    turnRight: () => nudge(rotate(-turn), 'rotate'),
    longer: () => nudge(resize(0, 0.05), 'size'),
    shorter: () => nudge(resize(0, -0.05), 'size'),
    wider: () => nudge(resize(1, 0.05), 'size'),
    narrower: () => nudge(resize(1, -0.05), 'size'),
    taller: () => nudge(resize(2, 0.05), 'size'),
    lower: () => nudge(resize(2, -0.05), 'size'),
    flip: () => flip(),
    track: () => track(),
    interpolate: () => interpolateTrack(),
    next: () => go(1),
    previous: () => go(-1),
    frameBox: () => editor.selected && viewer.frameBox(editor.selected),
    topView: () => viewer.topView(),
    toggleGround: () => { viewer.setShowGround(!viewer.showGround); $('#show-ground').checked = viewer.showGround; },
    toggleColour: () => { const mode = viewer.colourMode === 'height' ? 'reflectance' : 'height'; setColour(mode); $('#colour').value = mode; },
  };
  const action = actions[KEY_ACTIONS.get(key) ?? KEY_ACTIONS.get(key.length === 1 ? key.toLowerCase() : key)];
  if (action) { event.preventDefault(); action(); }
});
window.addEventListener('keyup', (event) => { if (event.key === 'a' || event.key === 'A') aHeld = false; });
window.addEventListener('blur', () => { aHeld = false; });
window.addEventListener('beforeunload', (event) => {
  if (editor.dirty) { event.preventDefault(); event.returnValue = ''; }
});

$('#save').addEventListener('click', save);
$('#objects .accept-all').addEventListener('click', acceptAll);
$('.interpolate').addEventListener('click', interpolateTrack);
$('.flip').addEventListener('click', flip);
$('#frames .track-through').addEventListener('click', () => trackThrough(10));
$('#frames .open-review').addEventListener('click', openReview);
$('#track').addEventListener('click', track);
$('#propose').addEventListener('click', proposeAll);
$('#prev').addEventListener('click', () => go(-1));
$('#next').addEventListener('click', () => go(1));
$('#undo').addEventListener('click', () => editor.undo());
$('#redo').addEventListener('click', () => editor.redo());
$('#help-button').addEventListener('click', () => help.toggle(true));
$('#colour').addEventListener('change', (e) => setColour(e.target.value));

// Fusion instance colours come from the segmentation route: explained, not faked, when it is missing.
async function setColour(mode) {
  if (mode !== 'instance') { viewer.setColourMode(mode); return; }
  try {
    const result = await api.segmentation(editor.seq, editor.frame, camera.maskSource);
    viewer.setInstances(result.point_instances);
    viewer.setColourMode('instance');
  } catch (error) {
    $('#colour').value = viewer.colourMode;
    status(`Fusion instance colours are unavailable: ${error.message}`, 'warn', 8000);
  }
}
$('#show-ground').addEventListener('change', (e) => viewer.setShowGround(e.target.checked));
// Whether tracking into a frame also proposes the objects that entered it: kept for the next visit.
$('#propose-new').checked = localStorage.getItem('latte.proposeNew') !== 'off';
$('#propose-new').addEventListener('change', (e) => localStorage.setItem('latte.proposeNew', e.target.checked ? 'on' : 'off'));
$('#conflict .keep').addEventListener('click', () => { $('#conflict').hidden = true; });
$('#conflict .reload').addEventListener('click', async () => { await editor.reloadSaved(); });
$('#conflict .overwrite').addEventListener('click', async () => {
  if (await editor.overwrite()) { $('#conflict').hidden = true; status('Saved your version over the newer one.'); }
});

(async () => {
  try {
    await listing;
  } catch (error) {
    status(`Could not list the recordings: ${error.message}`, 'error', 0);
    return;
  }
  const seq = editor.sequences.find((s) => s.id === params.get('seq')) || editor.sequences[0];
  if (!seq) { status('No recordings found in the data folder.', 'warn', 0); return; }
  const frame = seq.frames.includes(params.get('frame')) ? params.get('frame') : seq.frames[0];
  draw.setClasses(editor.sizePriors);
  viewer.boxes.sureScore = editor.sureScore;
  frames.render();
  await open(seq.id, frame);
})();
