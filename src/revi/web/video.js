// The server's video stream in the browser: H.264 access units (Annex B, one a frame, the
// parameter sets on every keyframe: revi.codec.video's low-latency recipe) decoded by
// WebCodecs. Chromium on Linux decodes no HEVC, so a browser asks for "h264".

export class VideoError extends Error {}

/** The NAL unit types of an Annex B access unit. */
export function nalTypes(unit) {
  const types = [];
  for (let i = 0; i + 3 < unit.length; i++) {
    if (unit[i] === 0 && unit[i + 1] === 0 && unit[i + 2] === 1) {
      types.push(unit[i + 3] & 0x1f);
      i += 3;
    }
  }
  return types;
}

/** The codec string ("avc1.PPCCLL") of a keyframe's sequence parameter set. */
export function codecString(unit) {
  for (let i = 0; i + 6 < unit.length; i++) {
    if (unit[i] === 0 && unit[i + 1] === 0 && unit[i + 2] === 1 && (unit[i + 3] & 0x1f) === 7) {
      const hex = (b) => b.toString(16).padStart(2, "0");
      return `avc1.${hex(unit[i + 4])}${hex(unit[i + 5])}${hex(unit[i + 6])}`;
    }
  }
  throw new VideoError("the first video frame has no sequence parameter set");
}

/** WebCodecs' VideoDecoder over the stream: `decode(frame, unit)`; `onFrame(frame,
 * videoFrame, ms)` gets each picture and how long its decoding took (close it). */
export class VideoStream {
  constructor(fps, onFrame, onError) {
    this.fps = fps;
    this.started = new Map(); // timestamp -> performance.now() when it went in
    this.decoder = null;
    this.onFrame = onFrame;
    this.onError = onError;
  }

  decode(frame, unit) {
    const key = nalTypes(unit).includes(5);
    if (this.decoder === null) {
      if (!key) throw new VideoError(`video frame ${frame} before any keyframe`);
      this.decoder = new VideoDecoder({
        output: (picture) => this.output(picture),
        error: (err) => this.onError(err),
      });
      this.decoder.configure({ codec: codecString(unit), optimizeForLatency: true });
    }
    const timestamp = Math.round((frame * 1e6) / this.fps);
    this.started.set(timestamp, performance.now());
    this.decoder.decode(new EncodedVideoChunk({ type: key ? "key" : "delta", timestamp, data: unit }));
  }

  output(picture) {
    const began = this.started.get(picture.timestamp);
    this.started.delete(picture.timestamp);
    const frame = Math.round((picture.timestamp * this.fps) / 1e6);
    this.onFrame(frame, picture, performance.now() - began);
  }

  async close() {
    if (this.decoder !== null && this.decoder.state === "configured") await this.decoder.flush();
    if (this.decoder !== null && this.decoder.state !== "closed") this.decoder.close();
  }
}

/** The same stream decoded in a worker (video-worker.js): `decode(frame, unit)`;
 * `onFrame(frame, rgba, ms)` gets each picture as RGBA bytes (a Uint8ClampedArray). */
export class WorkerVideo {
  constructor(fps, width, height, onFrame, onError) {
    this.setup = { fps, width, height };
    this.worker = new Worker(new URL("./video-worker.js", import.meta.url), { type: "module" });
    this.closed = null;
    this.worker.onmessage = ({ data }) => {
      if (data.type === "frame") onFrame(data.frame, new Uint8ClampedArray(data.rgba), data.ms);
      else if (data.type === "error") onError(new VideoError(data.message));
      else if (data.type === "closed") this.closed();
    };
    this.worker.onerror = (event) => onError(new VideoError(event.message || "the video worker failed"));
  }

  decode(frame, unit) {
    const copy = unit.slice().buffer;
    this.worker.postMessage({ type: "decode", ...this.setup, frame, unit: copy }, [copy]);
  }

  async close() {
    await new Promise((resolve) => {
      this.closed = resolve;
      this.worker.postMessage({ type: "close" });
    });
    this.worker.terminate();
  }
}
