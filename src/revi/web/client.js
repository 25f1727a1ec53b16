// The page's side of a session: a port of revi.stream.client's ClientPipeline for the
// browser. It decodes every stream (the video through WebCodecs, the map, the state, the
// pose streams through each asset's codebook), decides each interval's split
// (control.js), draws its own set with three.js from the poses and the view it received
// (stage.js), and composes the frame with the server's video by the map (view.js).
//
// Its client time is normalised by its own full render, not the server's: a browser's
// GPU is not the server's, and Θ is the share of what drawing everything costs this
// page. The page times that once an interval (the running median of those draws and the
// stage's first ones), under the same load as its set's draws. The adapter learns the
// ratio of the server's prices to what the page measures, as the Python client's does.

import { ChunkType } from "./wire.js";
import { WorkerVideo } from "./video.js";
import { FrameDecoder, WeightDecoder, stateFromVector } from "./weights.js";
import { MapDecoder } from "./map.js";
import { Codebook } from "./codebook.js";
import { Controller, estimatesOf, setTime } from "./control.js";
import { splitView } from "./view.js";

const POSES = [ChunkType.WEIGHTS, ChunkType.SHADOW];

export function median(values) {
  const sorted = [...values].sort((a, b) => a - b);
  return sorted.length ? sorted[Math.floor(sorted.length / 2)] : 0;
}

export class PageClient {
  /** `stage`: the page's three.js scene (null: a plain video client); `theta`: the
   * target client time; `check`: also draw the whole scene every frame, for scoring;
   * `onFrame(record)`: each frame as it is shown. */
  constructor(welcome, stage, { theta = 0.5, check = false, onFrame = () => {}, onError = () => {} } = {}) {
    this.welcome = welcome;
    this.stage = stage;
    this.theta = theta;
    this.check = check;
    this.onFrame = onFrame;
    this.ids = welcome.assets.map((a) => a.id);
    this.background = new Set(welcome.assets.filter((a) => a.kind === "background").map((a) => a.id));
    this.dynamic = new Set(welcome.assets.filter((a) => a.dims > 0).map((a) => a.id));
    this.controller = welcome.full_cloud ? null : new Controller(welcome.mode, theta);
    this.codebooks = new Map(); // stream id -> Codebook
    this.states = new WeightDecoder();
    this.maps = new MapDecoder(welcome.height, welcome.width);
    this.poses = new Map(); // chunk type -> FrameDecoder, once the models are in
    const { fps, width, height } = welcome;
    this.video = new WorkerVideo(fps, width, height, (frame, rgba, ms) => this.picture(frame, rgba, ms), onError);
    this.waiting = new Map(); // frame -> resolve(its decoded picture)
    this.records = new Map(); // interval -> its decision and what it cost
    this.manifest = null;
    this.view = null;
    this.pending = [];
    this.shown = Promise.resolve();
    this.lastVideo = null; // RGBA bytes of the server's last picture
    this.lastMap = null;
    this.fullSamples = stage ? [stage.fullMs] : [];
  }

  addModel(chunk) {
    if (!(chunk.stream >= 0 && chunk.stream < this.ids.length)) throw new Error(`model for stream ${chunk.stream}: no such asset`);
    this.codebooks.set(chunk.stream, Codebook.fromBytes(chunk.payload, this.welcome.assets[chunk.stream].dims));
    const steps = Object.fromEntries([...this.codebooks].map(([i, book]) => [i, book.step]));
    for (const kind of POSES) this.poses.set(kind, new FrameDecoder(steps));
  }

  /** The request for a manifest's interval (the controller's split). */
  onManifest(m) {
    this.manifest = m;
    const estimates = estimatesOf(m);
    const split = this.controller.decide(estimates);
    this.records.set(m.interval, {
      interval: m.interval,
      theta: this.controller.theta,
      client: split.client,
      server: split.server,
      predictedC: setTime(estimates, split.client, this.controller.order, m.c_fixed),
      clientMs: [],
    });
    const d = Object.fromEntries(m.assets.filter((a) => split.client.includes(a.id) && a.d).map((a) => [a.id, a.d]));
    return { type: "request", interval: m.interval, client: split.client, server: split.server, order: split.order, d };
  }

  onAccepted(a) {
    const w = this.welcome;
    this.view = splitView(this.ids, this.background, this.dynamic, a.client, a.server, w.mask === "video", w.static_shadows);
    let rec = this.records.get(a.interval);
    if (!rec) {
      // An interval with no manifest of its own: it streams on the last decision's split.
      rec = { interval: a.interval, theta: this.controller?.theta ?? 0, client: [], server: [], predictedC: 0, clientMs: [], decided: false };
      this.records.set(a.interval, rec);
    }
    if (String(rec.client) !== String(a.client)) {
      rec.client = a.client;
      rec.server = a.server;
      const m = this.manifest;
      rec.predictedC = m && this.controller ? setTime(estimatesOf(m), a.client, this.controller.order, m.c_fixed) : 0;
    }
    rec.crf = a.crf;
  }

  /** A frame's chunk; at its END the frame is decoded and shown, in order. */
  onChunk(chunk) {
    if (chunk.type !== ChunkType.END) {
      this.pending.push(chunk);
      return null;
    }
    const chunks = this.pending;
    this.pending = [];
    const frame = chunk.frame;
    const got = this.decode(frame, chunks);
    this.shown = this.shown.then(() => this.show(frame, got));
    return this.shown;
  }

  decode(frame, chunks) {
    // The view too: an accepted for the next interval can come before this frame is shown.
    const got = { poses: {}, bytes: {}, view: this.view };
    for (const c of chunks) {
      got.bytes[c.type] = (got.bytes[c.type] || 0) + c.payload.length;
      if (c.type === ChunkType.STATE) {
        const { values } = this.states.decode(c.payload);
        got.state = stateFromVector(values, this.welcome.lights.length);
      } else if (c.type === ChunkType.MASK) {
        got.map = this.maps.decode(c.payload).map; // shown in order: decoding runs ahead
      } else if (c.type === ChunkType.VIDEO) {
        got.video = new Promise((resolve) => this.waiting.set(frame, resolve));
        this.video.decode(frame, c.payload);
      } else if (POSES.includes(c.type)) {
        const decoder = this.poses.get(c.type);
        if (!decoder) throw new Error(`pose chunk of frame ${frame} before any model`);
        for (const [i, latents] of decoder.decode(c.payload, frame)) {
          got.poses[this.ids[i]] = this.codebooks.get(i).weights(latents);
        }
      }
    }
    if (!got.state) throw new Error(`frame ${frame} has no state chunk`);
    return got;
  }

  /** A decoded picture (RGBA bytes, from the decoding worker) to the frame awaiting it. */
  picture(frame, rgba, ms) {
    const resolve = this.waiting.get(frame);
    this.waiting.delete(frame);
    if (resolve) resolve({ rgba, ms });
  }

  async show(frame, got) {
    const interval = Math.floor(frame / this.welcome.interval);
    this.endIntervalsBefore(interval);
    let decodeMs = null;
    if (got.map) this.lastMap = got.map;
    if (got.video) {
      const { rgba, ms } = await got.video;
      this.lastVideo = rgba;
      decodeMs = ms;
    }
    const view = got.view;
    const record = { frame, interval, bytes: got.bytes, decodeMs, clientMs: 0, client: view ? view.client : [] };
    this.lastState = got.state;
    record.camera = got.state.position;
    if (this.stage) {
      if (frame % this.welcome.interval === 0) this.timeFullRender(frame, got.state);
      record.clientMs = this.compose(frame, got, view);
      if (view && view.client.length) this.records.get(interval)?.clientMs.push(record.clientMs);
      if (this.check) {  // the composite, then the page's full render beside it
        record.composite = this.stage.canvas.toDataURL("image/png");
        const all = new Set(this.ids);
        this.stage.poseClip(frame);
        this.stage.draw(all, all, "sky");
        record.full = this.stage.canvas.toDataURL("image/png");
      }
    }
    record.video = this.lastVideo;
    this.onFrame(record);
  }

  /** The page's full render of `frame`, timed (the divisor of its client time). */
  timeFullRender(frame, state) {
    const all = new Set(this.ids);
    this.stage.show(state);
    this.stage.poseClip(frame);
    this.fullSamples.push(this.stage.draw(all, all, "sky"));
  }

  get fullMs() {
    return median(this.fullSamples);
  }

  /** The frame on the stage's canvas as the split's view composes it: the page's set
   * drawn from the poses and view it received, over the server's video or under it
   * where the map says (revi.render.view.SplitView.compose). Returns the page's client
   * time: posing and drawing its set (0 when it draws nothing). */
  compose(frame, got, view) {
    const stage = this.stage;
    stage.show(got.state);
    if (!view || !view.client.length) {
      stage.overlay(this.lastVideo);
      return 0;
    }
    const started = performance.now();
    for (const id of [...view.client, ...view.posed]) {
      if (!this.dynamic.has(id)) continue;
      if (!got.poses[id]) throw new Error(`frame ${frame}: no poses for ${id}`);
      stage.assets[id].pose(got.poses[id]);
    }
    const under = !view.backgroundOnClient; // the client's set over the server's frame
    if (under) stage.overlay(this.lastVideo);
    stage.draw(new Set(view.client), new Set(view.casters), under ? "kept" : "sky");
    const ms = performance.now() - started;
    if (view.masked) stage.overlay(this.lastVideo, this.lastMap);
    return ms;
  }

  /** Every interval before `interval` not yet fed back: its measured client time. */
  endIntervalsBefore(interval) {
    if (!this.controller) return;
    for (const rec of [...this.records.values()].sort((a, b) => a.interval - b.interval)) {
      if (rec.interval >= interval || rec.done) continue;
      rec.done = true;
      if (!rec.clientMs.length && rec.client.length) continue; // no frame of it was shown
      const full = this.stage ? this.fullMs : 0;
      // The median, not the mean: on a host the page shares with the server, a draw now
      // and then waits 100-800 ms for its GPU process (the set's cost is 2-4 ms).
      const measured = rec.clientMs.length && full > 0 ? median(rec.clientMs) / full : 0;
      rec.measuredC = measured;
      rec.thetaAfter = this.controller.observe(measured, this.theta, rec.predictedC, measured, rec.decided !== false);
    }
  }

  async close() {
    await this.shown;
    await this.video.close();
    this.endIntervalsBefore(Infinity);
  }
}
