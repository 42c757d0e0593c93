// The only module that calls fetch: every request of the page goes through Api.

export class ApiError extends Error {
  // body: the whole JSON error ({error, detail, ...}: a refused one-click's `place`, say).
  constructor(status, error, detail, body = {}) {
    super(detail || error || `HTTP ${status}`);
    this.status = status;
    this.error = error;
    this.body = body;
  }
}

export class ConflictError extends ApiError {
  constructor(detail, revision) {
    super(409, 'conflict', detail);
    this.revision = revision;
  }
}

const enc = encodeURIComponent;

function bytesOf(base64) {
  return Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
}

function base64Of(typed) {
  const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(text);
}

// Painted points (Map index -> [semantic, instance]) as the server takes them: sorted indices, base64
// of little-endian int32 / uint16 / uint16 (the page runs on little-endian machines, as every browser does).
export function encodePainted(painted) {
  const indices = Int32Array.from([...painted.keys()].sort((a, b) => a - b));
  const semantic = Uint16Array.from(indices, (i) => painted.get(i)[0]);
  const instance = Uint16Array.from(indices, (i) => painted.get(i)[1]);
  return { indices: base64Of(indices), semantic: base64Of(semantic), instance: base64Of(instance) };
}

const u16 = (base64) => new Uint16Array(bytesOf(base64).buffer);

// {semantic, instance} base64 of little-endian uint16 (N each) -> the same as Uint16Arrays.
function decodeLabels(labels) {
  return { semantic: u16(labels.semantic), instance: u16(labels.instance) };
}

// Painted points as the server sends them ({indices, semantic, instance}) -> Map index -> [semantic, instance].
function decodePainted(wire) {
  const indices = decodeInt32(wire.indices);
  const { semantic, instance } = decodeLabels(wire);
  const painted = new Map();
  indices.forEach((index, k) => painted.set(index, [semantic[k], instance[k]]));
  return painted;
}

// Per-point ids sent as base64 of little-endian int32 (N) -> Int32Array.
export function decodeInt32(base64) {
  return new Int32Array(bytesOf(base64).buffer);
}

export class Api {
  frameUrl(seq, frame, what) {
    return `/api/frames/${enc(seq)}/${enc(frame)}/${what}`;
  }

  async request(url, options = {}) {
    const response = await fetch(url, options);
    if (response.ok) return response;
    let body = {};
    try { body = await response.json(); } catch { /* not JSON: keep the status */ }
    if (response.status === 409) throw new ConflictError(body.detail, body.revision);
    throw new ApiError(response.status, body.error, body.detail, body);
  }

  async json(url, options) {
    return (await this.request(url, options)).json();
  }

  // Who is annotating: sent with every request as X-Latte-User (the history names them); null: nobody.
  user = null;

  send(method, url, body) {
    const headers = { 'Content-Type': 'application/json' };
    if (this.user) headers['X-Latte-User'] = this.user;
    return this.json(url, { method, headers, body: JSON.stringify(body) });
  }

  sequences() { return this.json('/api/sequences'); }

  // {classes, size_priors: {class: [l, w, h]}, priors: {class: {size, source, learned, ...}}}: the one
  // class table of the tool, with the size priors in force (learned in this project or the defaults).
  classes() { return this.json('/api/classes'); }

  // reset: the class back to its default size prior (true) or to what this project learned (false).
  setPrior(label, reset) { return this.send('POST', `/api/classes/${encodeURIComponent(label)}/prior`, { reset }); }

  // N x 4 float32 [x, y, z, reflectance], straight from the response bytes.
  async points(seq, frame) {
    const response = await this.request(this.frameUrl(seq, frame, 'points'));
    return new Float32Array(await response.arrayBuffer());
  }

  async ground(seq, frame) {
    const response = await this.request(this.frameUrl(seq, frame, 'ground'));
    return new Uint8Array(await response.arrayBuffer());
  }

  // camera: one of the frame's camera names (null: its first).
  imageUrl(seq, frame, camera = null) {
    const url = this.frameUrl(seq, frame, 'image');
    return camera ? `${url}?camera=${encodeURIComponent(camera)}` : url;
  }

  calibration(seq, frame) { return this.json(this.frameUrl(seq, frame, 'calibration')); }

  // {occluded (0-3), occluded_share, rays, truncated}: what the export computes where the annotator sets nothing.
  visibility(seq, frame, box) { return this.send('POST', this.frameUrl(seq, frame, 'visibility'), { box }); }
  annotation(seq, frame) { return this.json(this.frameUrl(seq, frame, 'annotation')); }

  // boxes: the frame's boxes near the click as the page has them (a click on one of them answers
  // duplicate_of).  {box, point_count, shape_class, label, duplicate_of}
  // indices: the answer names the cluster's points too (point_indices, decoded to an Int32Array).
  async oneclick(seq, frame, point, boxes = [], label = null, indices = false) {
    const answer = await this.send('POST', this.frameUrl(seq, frame, 'oneclick'), indices ? { point, boxes, label, indices }
      : { point, boxes, label });
    if (answer.point_indices) answer.point_indices = decodeInt32(answer.point_indices);
    return answer;
  }

  // {boxes (source 'auto', attributes.score / .proposal), camera}: proposals for the whole frame, unsaved;
  // those overlapping `boxes` (the page's) are left out.
  propose(seq, frame, boxes = []) { return this.send('POST', this.frameUrl(seq, frame, 'propose'), { boxes }); }

  // {center: [x, y], label, size?: [l, w], yaw?} -> {box} standing on the ground, unsaved.
  place(seq, frame, footprint) { return this.send('POST', this.frameUrl(seq, frame, 'place'), footprint); }

  // {boxes}: the recording's own labels of the frame (KITTI label_2), read-only.
  reference(seq, frame) { return this.json(this.frameUrl(seq, frame, 'reference')); }

  // {revisions: [{revision, user, time, boxes}]}, oldest first.
  history(seq, frame) { return this.json(this.frameUrl(seq, frame, 'history')); }

  // Revision `old` saved again as the revision after `revision` (history is never rewritten).
  restore(seq, frame, revision, old) {
    return this.send('POST', this.frameUrl(seq, frame, 'restore'), { revision, restore: old });
  }

  // deleted: boxes the annotator deleted that no saved revision held (remembered, not proposed again);
  // painted: Map point index -> [semantic, instance], the points labelled by hand (null: keep the saved).
  save(seq, frame, revision, boxes, deleted = [], painted = null) {
    const body = { revision, boxes };
    if (deleted.length) body.deleted = deleted;
    if (painted) body.painted = encodePainted(painted);
    return this.send('PUT', this.frameUrl(seq, frame, 'annotation'), body);
  }

  // {firstPass: {semantic, instance} (Uint16Array N), painted: Map, labelSet}: the labels `boxes` give the
  // points, the saved hand-painted ones, and the recording's label set ({labels, paint, classes, ground}).
  async pointLabels(seq, frame, boxes) {
    const answer = await this.send('POST', this.frameUrl(seq, frame, 'point_labels'), { boxes });
    return { firstPass: decodeLabels(answer.first_pass), painted: decodePainted(answer.painted), labelSet: answer.label_set };
  }

  // The stretch of the drive around `frame`, its static world aggregated through the poses:
  // {stretch: {index, frames, voxel}, points: Float32Array M x 4 (this frame's coordinates), ground: Uint8Array,
  // firstPass: {semantic, instance}, painted: Map, revision, token, labelSet}.
  async world(seq, frame, voxel = 'auto') {
    const answer = await this.json(`${this.frameUrl(seq, frame, 'world')}?voxel=${enc(voxel)}`);
    return { stretch: answer.stretch, points: new Float32Array(bytesOf(answer.points).buffer), ground: bytesOf(answer.ground),
      firstPass: decodeLabels(answer.first_pass), painted: decodePainted(answer.painted),
      revision: answer.revision, token: answer.token, labelSet: answer.label_set, warning: answer.warning };
  }

  // {revision, voxels}: the painted points of the stretch served for `frame` at `voxel` saved (all of them).
  saveWorld(seq, frame, voxel, token, revision, painted) {
    return this.send('PUT', `/api/sequences/${enc(seq)}/world`,
      { frame, voxel, token, revision, painted: encodePainted(painted) });
  }

  // {frames, tracks: [{track_id, label, cells: one of 'vmp-.' a frame}], untracked, unverified: {frame: [box ids]}, counts}
  review(seq) { return this.json(`/api/sequences/${enc(seq)}/review`); }

  // {boxes: {frame: box}, keyframes, not_refitted, written}: the frames between a track's keyframes filled;
  // with save, written into them as new revisions (never over a verified box).
  interpolate(seq, trackId, save = false) {
    return this.send('POST', `/api/sequences/${encodeURIComponent(seq)}/interpolate`, { track_id: trackId, save });
  }

  // {written: [frame], revisions: {frame: [before, after]}}: the track's unverified boxes after fromFrame
  // turned 180 degrees (each frame saved).
  flipTrack(seq, trackId, fromFrame) {
    return this.send('POST', `/api/sequences/${enc(seq)}/flip_track`, { track_id: trackId, from_frame: fromFrame });
  }

  // {written: {frame: [revision before, after]}, track_id}: a whole track edited ('relabel' {track_id, label},
  // 'merge' {track_id, into}, 'split' {track_id, at_frame}), every saved frame but `skip` written.
  editTrack(seq, op, body) {
    return this.send('POST', `/api/sequences/${enc(seq)}/tracks/${enc(op)}`, body);
  }

  // {revisions: {frame: new revision}}: frames {frame: [revision now, revision to bring back]} restored
  // as one (a ConflictError, nothing written, where one was saved since).
  restoreFrames(seq, frames) {
    return this.send('POST', `/api/sequences/${enc(seq)}/restore_frames`, { frames });
  }

  // {frames, unchanged, lost: {track: frame}, notes}: this frame's tracks carried through `count` frames,
  // each saved, as a job of the server's; onProgress(done, total, job) while it runs (job.id cancels it).
  async trackThrough(seq, frame, count, backward = false, onProgress = null) {
    const { job } = await this.send('POST', this.frameUrl(seq, frame, 'track_through'), { frames: count, backward });
    return this.waitForJob(job, onProgress);
  }

  // Read a background job until it ends: its result (a cancelled job's too), or an ApiError.
  async waitForJob(job, onProgress = null, every = 250) {
    for (;;) {
      if (onProgress) onProgress(job.done, job.total, job);
      if (job.state === 'done' || job.state === 'cancelled') return { ...job.result, cancelled: job.state === 'cancelled' };
      if (job.state === 'failed') throw new ApiError(500, job.error, job.detail, job);
      await new Promise((resolve) => { setTimeout(resolve, every); });
      job = await this.json(job.url);
    }
  }

  cancelJob(job) { return this.send('POST', `${job.url}/cancel`, {}); }

  // {boxes (all of toFrame: its own and the tracked ones), refound, predicted, hidden: [track], new, associated,
  // notes}; proposeNew: the objects that entered it are proposed too
  propagate(seq, frame, toFrame, proposeNew = true) {
    return this.send('POST', this.frameUrl(seq, frame, 'propagate'), { to_frame: toFrame, propose_new: proposeNew });
  }

  // source: 'auto' (the frame's masks file, else Mask R-CNN), 'masks' or 'maskrcnn' (the same names the answers use).
  // {source, instances, point_instances (Int32Array: one id per point, -1 for none), masked_image_url}
  // camera: one of the frame's camera names (null: its first).
  async segmentation(seq, frame, source = 'auto', camera = null) {
    const result = await this.send('POST', this.frameUrl(seq, frame, 'segmentation'), { source, ...(camera ? { camera } : {}) });
    return { ...result, point_instances: decodeInt32(result.point_instances) };
  }

  // {label, score, source ('masks', 'maskrcnn' or 'classifier'), in_fov, crop_url, classifier_top?, unavailable?}
  label(seq, frame, box, source = 'auto', camera = null) {
    return this.send('POST', this.frameUrl(seq, frame, 'label'), { box, source, ...(camera ? { camera } : {}) });
  }
}
