// The page's composition root: builds the state, the views, the panels and the controllers, and
// wires the buttons and the editor's events to them.  No logic of its own beyond that.

import { Annotator } from './Annotator.js';
import { AttributesForm } from './AttributesForm.js';
import { Api } from './api.js';
import { BoxForm } from './BoxForm.js';
import { CameraPanel } from './CameraPanel.js';
import { ClipboardController } from './controllers/ClipboardController.js';
import { ClassSizesDialog } from './ClassSizesDialog.js';
import { ConflictBanner } from './ConflictBanner.js';
import { OneClickController } from './controllers/OneClickController.js';
import { PointLabelController } from './controllers/PointLabelController.js';
import { ReviewController } from './controllers/ReviewController.js';
import { TrackEditController } from './controllers/TrackEditController.js';
import { TrackingController } from './controllers/TrackingController.js';
import { WorldLabelController } from './controllers/WorldLabelController.js';
import { DrawTool } from './DrawTool.js';
import { Editor } from './Editor.js';
import { FrameNavigator } from './controllers/FrameNavigator.js';
import { FramePanel } from './FramePanel.js';
import { HandleDrag } from './HandleDrag.js';
import { HistoryDialog } from './HistoryDialog.js';
import { Keyboard } from './Keyboard.js';
import { ObjectTable } from './ObjectTable.js';
import { PageChrome } from './PageChrome.js';
import { ReferencePanel } from './ReferencePanel.js';
import { ReviewPanel } from './ReviewPanel.js';
import { ShortcutHelp } from './ShortcutHelp.js';
import { SideViews } from './SideViews.js';
import { StatusLine } from './StatusLine.js';
import { Viewer } from './Viewer.js';
import { ViewControls } from './ViewControls.js';

const $ = (selector) => document.querySelector(selector);
const timings = { start: performance.now() };
const api = new Api();
const editor = new Editor(api);
// Ask for the recordings, and for the frame the URL names, before the views are built.
const params = new URLSearchParams(location.search);
const listing = editor.loadSequences();

const statusLine = new StatusLine($('#status'));
const status = (...args) => statusLine.show(...args);
const viewer = new Viewer($('#viewer'));
const help = new ShortcutHelp($('#help'));
const trackEdits = new TrackEditController({ editor, api, status, element: $('#track-edit') });
const table = new ObjectTable($('#objects'), editor, viewer, (id, text) => trackEdits.setTrackId(id, text));
const reference = new ReferencePanel($('#objects'), editor, viewer);
const camera = new CameraPanel($('#camera'), editor);
const sideViews = new SideViews($('#sideviews'), editor, viewer);
const draw = new DrawTool(editor, viewer, $('#draw'), $('#draw-class'));
sideViews.drawTool = draw;
new BoxForm($('#boxform'), editor, $('.form-error')); // eslint-disable-line no-new
new AttributesForm($('#box-attributes'), editor, api); // eslint-disable-line no-new
new HandleDrag(viewer, editor); // eslint-disable-line no-new
const frames = new FramePanel($('#frames'), editor, (seq, frame) => nav.open(seq, frame));
const panel = new ReviewPanel($('#review'), editor, api, (frame, trackId) => review.openTrackBox(frame, trackId));
const history = new HistoryDialog($('#history'), editor, api, status);
const sizes = new ClassSizesDialog($('#sizes'), editor, api, status);
new ConflictBanner($('#conflict'), editor, status); // eslint-disable-line no-new
const annotator = new Annotator($('#annotator'), $('#ask-name'), editor, api, status);
const view = new ViewControls({ editor, viewer, api, status, colour: $('#colour'), ground: $('#show-ground'),
  maskSource: () => camera.maskSource });
new PageChrome({ editor, viewer, draw, reference, status, timings }); // eslint-disable-line no-new
const oneClick = new OneClickController({ editor, viewer, api, status, timings });
const tracking = new TrackingController({ editor, api, status, proposeNew: $('#propose-new') });
const clipboard = new ClipboardController({ editor, status });
const labels = new PointLabelController({ editor, viewer, api, status, element: $('#point-labels') });
const world = new WorldLabelController({ editor, viewer, api, status, labels, element: $('#point-labels') });
const nav = new FrameNavigator({ editor, viewer, tracking, status, timings });
const review = new ReviewController({ editor, viewer, api, status, open: (seq, frame) => nav.open(seq, frame),
  panel, table });
window.latte = { editor, viewer, sideViews, draw, camera, labels, world, review: panel, timings };
async function save() {
  if (world.active) { await world.save(); return; }
  try {
    if (await editor.save()) status(`Saved ${editor.frame} (revision ${editor.revision})`);
  } catch (error) {
    status(`Save failed: ${error.message}. Your edits are still here.`, 'error', 0);
  }
}

// The actions the shortcut table (keymap.js) names that are the page's; Keyboard.js has the box edits.
const escape = () => {
  help.toggle(false);
  history.close();
  sizes.close();
  if (panel.isOpen) panel.close();
  else if (camera.enlarged) camera.enlarge(false);
  else if (labels.active) labels.toggle(false);
  else if (draw.active) draw.toggle(false);
  else editor.select(null);
};
new Keyboard({ // eslint-disable-line no-new
  editor,
  save,
  dialogOpen: () => panel.isOpen || history.isOpen || sizes.isOpen || annotator.asking,
  arm: () => { oneClick.armed = true; },
  actions: world.guarded({
    help: () => help.toggle(),
    escape,
    nextUnverified: () => review.inTurn(() => review.nextUnverified()),
    accept: () => review.inTurn(() => review.accept()),
    draw: () => draw.toggle(),
    propose: () => oneClick.proposeAll(),
    verify: () => review.toggleVerified(),
    flip: () => tracking.flip(),
    track: () => tracking.track(),
    interpolate: () => tracking.interpolate(),
    next: () => nav.go(1),
    previous: () => nav.go(-1),
    frameBox: () => editor.selected && viewer.frameBox(editor.selected),
    topView: () => viewer.topView(),
    toggleGround: () => view.toggleGround(),
    enlargeCamera: () => camera.enlarge(),
    paintLabels: () => labels.toggle(),
    paintWorld: () => world.toggle(),
    digit: (d) => labels.active && labels.typeClass(d),
    toggleColour: () => view.toggleColour(),
    copy: () => clipboard.copy(),
    remove: () => table.remove(),
    paste: () => clipboard.paste(),
  }),
});

const buttons = {
  '#save': save,
  '#objects .accept-all': () => review.acceptAll(),
  '.interpolate': () => tracking.interpolate(),
  '.flip': () => tracking.flip(),
  '#frames .track-through': () => tracking.trackThrough(10),
  '#frames .open-review': () => review.openOverview(),
  '#frames .open-history': () => history.open(),
  '#objects .open-sizes': () => sizes.open(),
  '#track': () => tracking.track(),
  '#propose': () => oneClick.proposeAll(),
  '#prev': () => nav.go(-1),
  '#next': () => nav.go(1),
  '#undo': () => editor.undo(),
  '#redo': () => editor.redo(),
  '#help-button': () => help.toggle(true),
};
for (const [selector, run] of Object.entries(world.guarded(buttons))) $(selector).addEventListener('click', run);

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
  await nav.open(seq.id, frame);
})();
