// A frame's boxes on a camera image: projected through one camera's calibration, drawn with their
// id and class, and found again under a click.

import { BoxLayer, boxStyle } from './BoxLayer.js';
import { shortId } from './ObjectTable.js';

const EDGES = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]];

export function corners(box) {
  const [l, w, h] = box.size;
  const c = Math.cos(box.yaw);
  const s = Math.sin(box.yaw);
  const out = [];
  for (const z of [-h / 2, h / 2]) {
    for (const [x, y] of [[l / 2, w / 2], [-l / 2, w / 2], [-l / 2, -w / 2], [l / 2, -w / 2]]) {
      out.push([box.center[0] + c * x - s * y, box.center[1] + s * x + c * y, box.center[2] + z]);
    }
  }
  return out;
}

// Depth of a LiDAR point in front of the camera (rectified z).
function depthOf(calibration, xyz) {
  const T = calibration.T_rect_velo;
  return T[2][0] * xyz[0] + T[2][1] * xyz[1] + T[2][2] * xyz[2] + T[2][3];
}

// LiDAR point -> pixel through T_rect_velo then P2 (the camera's projection); null nearer the
// camera than the server's near plane (calibration.near, the rule every projection of the tool uses).
export function project(calibration, xyz) {
  const T = calibration.T_rect_velo;
  const P = calibration.P2;
  const r = [0, 1, 2].map((i) => T[i][0] * xyz[0] + T[i][1] * xyz[1] + T[i][2] * xyz[2] + T[i][3]);
  if (r[2] < calibration.near) return null;
  const q = [0, 1, 2].map((i) => P[i][0] * r[0] + P[i][1] * r[1] + P[i][2] * r[2] + P[i][3]);
  return [q[0] / q[2], q[1] / q[2]];
}

function caption(ctx, text, x, y, colour, width) {
  const size = Math.max(11, Math.round(width / 90));
  ctx.font = `${size}px system-ui, sans-serif`;
  const w = ctx.measureText(text).width + 6;
  const left = Math.min(Math.max(0, x), Math.max(0, ctx.canvas.width - w));
  const top = Math.max(0, y - size - 4);
  ctx.setLineDash([]);
  ctx.fillStyle = 'rgba(17, 19, 24, 0.75)';
  ctx.fillRect(left, top, w, size + 4);
  ctx.fillStyle = colour;
  ctx.fillText(text, left + 3, top + size);
}

// Draw `boxes` on a canvas the size of the image (pixels times `scale`); returns what a click can hit,
// [{id, rect: [left, top, right, bottom] in image pixels, depth}], for the boxes wholly in front of
// the camera whose projection meets the image.  captions: each box's id and class beside it.
export function drawBoxes(ctx, calibration, boxes, selectedId, { scale = 1, captions = true } = {}) {
  const hits = [];
  const width = ctx.canvas.width / scale;
  const height = ctx.canvas.height / scale;
  for (const box of boxes) {
    const pts = corners(box).map((c) => project(calibration, c));
    if (pts.some((p) => p === null)) continue;
    const xs = pts.map((p) => p[0]);
    const ys = pts.map((p) => p[1]);
    const rect = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
    if (rect[2] < 0 || rect[3] < 0 || rect[0] > width || rect[1] > height) continue;
    const selected = box.id === selectedId;
    const style = boxStyle(box);
    const colour = `#${BoxLayer.colour(box, selected).toString(16).padStart(6, '0')}`;
    ctx.strokeStyle = colour;
    ctx.lineWidth = (selected || style === 'predicted' ? 3 : 2) * Math.max(scale, 0.5);
    ctx.setLineDash(style === 'solid' ? [] : [10 * scale, 6 * scale]);
    ctx.beginPath();
    for (const [a, b] of EDGES) {
      ctx.moveTo(pts[a][0] * scale, pts[a][1] * scale);
      ctx.lineTo(pts[b][0] * scale, pts[b][1] * scale);
    }
    ctx.stroke();
    if (captions) caption(ctx, `${shortId(box.id)} ${box.label ?? '?'}`, rect[0] * scale, rect[1] * scale, colour, ctx.canvas.width);
    hits.push({ id: box.id, rect, depth: depthOf(calibration, box.center) });
  }
  return hits;
}

// The box under pixel (x, y) of the image: of the projections holding it, the nearest the camera.
export function boxAt(hits, x, y) {
  const under = hits.filter(({ rect }) => x >= rect[0] && x <= rect[2] && y >= rect[1] && y <= rect[3]);
  under.sort((a, b) => a.depth - b.depth);
  return under.length ? under[0].id : null;
}
