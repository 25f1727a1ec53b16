// The page's video decoding, off its main thread: WebCodecs' decoder over the stream's
// access units (video.js), each picture turned into RGBA bytes here and handed back.
//   in:  {type: "decode", fps, width, height, frame, unit (ArrayBuffer)} | {type: "close"}
//   out: {type: "frame", frame, rgba (ArrayBuffer), ms} | {type: "error", message}
//        | {type: "closed"}

import { VideoStream } from "./video.js";

let stream = null;
let scratch = null;

function picture(frame, videoFrame, ms) {
  const { width, height } = scratch.canvas;
  scratch.drawImage(videoFrame, 0, 0);
  videoFrame.close();
  const rgba = scratch.getImageData(0, 0, width, height).data.buffer;
  self.postMessage({ type: "frame", frame, rgba, ms }, [rgba]);
}

const fail = (err) => self.postMessage({ type: "error", message: String(err) });

self.onmessage = async ({ data }) => {
  try {
    if (data.type === "decode") {
      if (stream === null) {
        scratch = new OffscreenCanvas(data.width, data.height).getContext("2d", { willReadFrequently: true });
        stream = new VideoStream(data.fps, picture, fail);
      }
      stream.decode(data.frame, new Uint8Array(data.unit));
    } else if (data.type === "close") {
      if (stream !== null) await stream.close();
      self.postMessage({ type: "closed" });
    }
  } catch (err) {
    fail(err);
  }
};
