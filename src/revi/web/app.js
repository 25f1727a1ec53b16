// The REVI page: a session with `revi serve` from the browser. For now the plain full
// cloud over H.264 (the whole frame as video, decoded by WebCodecs and drawn on the
// canvas), in real time; the page's split (three.js drawing the client's set) is next.
// With ?check=full the page also draws the whole scene itself in three.js for every
// frame, from the frame's state stream (camera, lights) and each asset's animation, and
// keeps both pictures in #result: how far its renderer is from the server's.
// The token comes in the URL's fragment (#token=...), which the browser never sends to a
// server; the WebSocket carries it as a subprotocol. What the page measured goes into
// #result as JSON, and the title becomes "done" (or "error") at the end: what a test
// waits on.

import { ChunkType, unpack } from "./wire.js";
import { VideoStream } from "./video.js";
import { WeightDecoder, stateFromVector } from "./weights.js";

const token = new URLSearchParams(location.hash.slice(1)).get("token");
// ?pace=N: frames a second (default: the scene's), for a machine that cannot draw at it.
const query = new URLSearchParams(location.search);
const pace = Number(query.get("pace")) || null;
const check = query.get("check") === "full";
const canvas = document.getElementById("view");
const context = canvas.getContext("2d");
const hud = document.getElementById("hud");
const result = { frames: 0, drawn: 0, bytes: {}, decode_ms: [], stalls: 0, errors: [] };
if (check) Object.assign(result, { checked: [], render_ms: [] });
const states = new Map(); // frame -> its view (camera, lights), from the state stream
let stage = null; // the page's three.js scene (scene.js), once loaded

function median(values) {
  if (!values.length) return 0;
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[Math.floor(sorted.length / 2)];
}

function showHud(welcome) {
  const seconds = Math.max(result.frames, 1) / (pace || welcome.fps);
  const streamed = Object.entries(result.bytes).filter(([kind]) => kind !== "model");
  const rows = streamed.map(
    ([kind, bytes]) => `<tr><td>${kind}</td><td class="n">${((8 * bytes) / 1000 / seconds).toFixed(1)} kbps</td></tr>`,
  );
  hud.innerHTML = `<b>${welcome.scene}</b> ${welcome.width}x${welcome.height}, ${welcome.fps} fps<br>
    full cloud, ${welcome.video.codec}<br>
    <table>${rows.join("")}
    <tr><td>frames</td><td class="n">${result.frames} / ${welcome.frames} at ${pace || welcome.fps} fps</td></tr>
    <tr><td>stalls over 2 periods</td><td class="n">${result.stalls}</td></tr>
    <tr><td>decode</td><td class="n">${median(result.decode_ms).toFixed(2)} ms</td></tr></table>`;
}

function finish(title) {
  document.getElementById("result").textContent = JSON.stringify(result);
  document.title = title;
}

function run() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const protocols = token ? ["revi", `revi.token.${token}`] : ["revi"];
  const ws = new WebSocket(`${scheme}://${location.host}/session`, protocols);
  ws.binaryType = "arraybuffer";
  let welcome = null;
  let video = null;
  let stateDecoder = null;
  let last = performance.now();
  ws.onopen = () => {
    const hello = { type: "hello", mode: "client-background", realtime: true, full_cloud: true, codecs: ["h264"] };
    if (pace) hello.pace = pace;
    ws.send(JSON.stringify(hello));
  };
  ws.onmessage = async (event) => {
    try {
      if (typeof event.data === "string") {
        const message = JSON.parse(event.data);
        if (message.type === "welcome") {
          welcome = message;
          result.welcome = { frames: message.frames, fps: message.fps, width: message.width, height: message.height };
          canvas.width = message.width;
          canvas.height = message.height;
          stateDecoder = new WeightDecoder();
          const staging = check ? await loaded : null;
          if (staging) stage = staging(message.width, message.height);
          video = new VideoStream(message.fps, (frame, picture, ms) => {
            context.drawImage(picture, 0, 0);
            picture.close();
            result.decode_ms.push(ms);
            result.drawn += 1;
            if (check) checkFrame(frame);
          }, (err) => result.errors.push(String(err)));
        } else if (message.type === "error") {
          result.errors.push(`${message.code}: ${message.message}`);
          if (message.fatal) finish("error");
        } else if (message.type === "bye") {
          await video.close();
          result.bye = message;
          showHud(welcome);
          await loaded;
          finish("done");
          ws.close();
        }
        return;
      }
      const chunk = unpack(new Uint8Array(event.data));
      const kind = Object.keys(ChunkType).find((k) => ChunkType[k] === chunk.type).toLowerCase();
      result.bytes[kind] = (result.bytes[kind] || 0) + chunk.payload.length;
      if (chunk.type === ChunkType.VIDEO) video.decode(chunk.frame, chunk.payload.slice());
      if (chunk.type === ChunkType.STATE) {
        const { values, frame } = stateDecoder.decode(chunk.payload);
        states.set(frame, stateFromVector(values, welcome.lights.length));
      }
      if (chunk.type === ChunkType.END) {
        result.frames += 1;
        const now = performance.now();
        if (result.frames > 1 && now - last > 2000 / (pace || welcome.fps)) result.stalls += 1;
        last = now;
        showHud(welcome);
      }
    } catch (err) {
      result.errors.push(String(err));
      finish("error");
      ws.close();
    }
  };
  ws.onerror = () => {
    result.errors.push("the connection failed (a wrong token is refused before it opens)");
    finish("error");
  };
}

// The page's own full render of `frame` beside the video's picture of it, both kept.
function checkFrame(frame) {
  const state = states.get(frame);
  states.delete(frame);
  if (!stage || !state) return;
  const all = new Set(Object.keys(stage.assets));
  stage.show(state);
  stage.poseClip(frame);
  result.render_ms.push(stage.draw(all, all));
  const own = document.getElementById("stage").toDataURL("image/png");
  result.checked.push({ frame, video: canvas.toDataURL("image/png"), page: own });
}

// The scene's assets through three.js, beside the stream (the split's client layer will
// draw them); what loaded goes into the result.
async function load() {
  try {
    const [{ loadScene }, { Stage }] = await Promise.all([import("./scene.js"), import("./stage.js")]);
    const scene = await loadScene(token);
    result.assets = Object.fromEntries(
      Object.entries(scene.assets).map(([id, a]) => [id, { joints: a.joints, morphs: a.morphs }]),
    );
    return (width, height) => {
      const own = document.getElementById("stage");
      [own.width, own.height] = [width, height];
      return new Stage(scene, width, height, own);
    };
  } catch (err) {
    result.assets_error = String(err);
    return null;
  }
}

// A check needs the scene before the first frame; the plain stream does not wait.
const loaded = load();
if (check) loaded.then(run);
else run();
