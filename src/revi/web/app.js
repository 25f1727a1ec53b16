// The REVI page: a session with `revi serve` from the browser, in real time. By default
// a REVI split (client-background at Θ = 0.5): the server streams its set as H.264
// (decoded by WebCodecs), the page draws its own set with three.js from the poses it
// receives and composes the two by the map (client.js). ?full=1 asks for the plain full
// cloud instead (the baseline); ?mode=client-foreground and ?theta=0.3 choose the split's
// mode and target; ?pace=N streams at N frames a second (for a machine that cannot draw
// at the scene's rate); ?check=full also draws the whole scene in three.js every frame
// and keeps both pictures in #result, for scoring.
//
// The token comes in the URL's fragment (#token=...), which the browser never sends to a
// server; the WebSocket carries it as a subprotocol. What the page measured goes into
// #result as JSON, and the title becomes "done" (or "error") at the end: what a test
// waits on.

import { ChunkType, unpack } from "./wire.js";
import { PageClient, median } from "./client.js";

const token = new URLSearchParams(location.hash.slice(1)).get("token");
const query = new URLSearchParams(location.search);
const pace = Number(query.get("pace")) || null;
const full = query.get("full") === "1";
const mode = query.get("mode") || "client-background";
let theta = Number(query.get("theta")) || 0.5;
const check = query.get("check") === "full";
const canvas = document.getElementById("view");
const context = canvas.getContext("2d");
const hud = document.getElementById("hud");
const KINDS = Object.fromEntries(Object.entries(ChunkType).map(([k, v]) => [v, k.toLowerCase()]));
let staging = null; // stage.js, once three.js has loaded (a page without it streams video)
// stall_gaps: each stall's [frame, ms since the frame before], to tell where they came.
const result = { frames: 0, drawn: 0, bytes: {}, decode_ms: [], client_ms: [], stalls: 0, stall_gaps: [], errors: [], shown: [] };

function kbps(bytes, frames, fps) {
  return (8 * bytes) / 1000 / (Math.max(frames, 1) / fps);
}

function showHud(welcome, client) {
  const fps = welcome.fps;
  const streamed = Object.entries(result.bytes).filter(([kind]) => kind !== "model");
  const total = streamed.reduce((s, [, b]) => s + b, 0);
  const rows = streamed.map(([kind, bytes]) => `<tr><td>${kind}</td><td class="n">${kbps(bytes, result.frames, fps).toFixed(1)} kbps</td></tr>`);
  const manifest = client?.manifest;
  // The full cloud's kbps as the server prices it (a few probe frames), not a measured stream.
  const against = manifest ? ` of ${manifest.full_cloud_kbps.toFixed(0)} full cloud (priced)` : "";
  const view = client?.view;
  const split = full
    ? "full cloud"
    : view
      ? `page draws ${view.client.join(", ") || "nothing"}; server ${view.server.join(", ") || "nothing"}`
      : "waiting for the first split";
  const last = [...(client?.records.values() ?? [])].filter((r) => r.measuredC !== undefined).pop();
  const time = last ? `${last.measuredC.toFixed(2)} against Θ ${theta} (θ ${last.thetaAfter.toFixed(2)})` : "-";
  hud.innerHTML = `<b>${welcome.scene}</b> ${welcome.width}x${welcome.height}, ${fps} fps, ${welcome.video.codec}<br>
    ${full ? "full cloud" : `${welcome.mode}, Θ ${theta}`}<br>${split}<br>
    <table>${rows.join("")}
    <tr><td>all</td><td class="n">${kbps(total, result.frames, fps).toFixed(1)} kbps${against}</td></tr>
    <tr><td>client time</td><td class="n">${time}</td></tr>
    <tr><td>frames</td><td class="n">${result.frames} / ${welcome.frames} at ${pace || fps} fps</td></tr>
    <tr><td>late (server dropped)</td><td class="n">${result.bye ? result.bye.dropped_frames : "-"}</td></tr>
    <tr><td>stalls over 2 periods</td><td class="n">${result.stalls}</td></tr>
    <tr><td>decode, render</td><td class="n">${median(result.decode_ms).toFixed(2)}, ${median(result.client_ms).toFixed(2)} ms</td></tr></table>`;
}

function finish(title) {
  document.getElementById("result").textContent = JSON.stringify(result);
  document.title = title;
}

function fail(err) {
  result.errors.push(String(err?.stack || err));
  finish("error");
}

/** A frame as the page shows it: its composite on the canvas, and what it measured. */
function shown(record, welcome, client) {
  if (!client.stage && record.video) {  // no three.js: the video alone, on the 2D canvas
    context.putImageData(new ImageData(record.video, welcome.width, welcome.height), 0, 0);
  }
  result.drawn += 1;
  if (record.decodeMs !== null) result.decode_ms.push(record.decodeMs);
  if (record.client.length) result.client_ms.push(record.clientMs);
  if (check) {
    const { frame, composite, full, camera } = record;
    const bytes = Object.values(record.bytes).reduce((sum, b) => sum + b, 0);
    result.shown.push({ frame, composite, full, camera, bytes, client: record.client });
  }
  showHud(welcome, client);
}

function run(stage) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const protocols = token ? ["revi", `revi.token.${token}`] : ["revi"];
  const ws = new WebSocket(`${scheme}://${location.host}/session`, protocols);
  ws.binaryType = "arraybuffer";
  let welcome = null;
  let client = null;
  let last = performance.now();
  ws.onopen = () => {
    const hello = { type: "hello", mode, realtime: true, full_cloud: full, codecs: ["h264"] };
    if (pace) hello.pace = pace;
    ws.send(JSON.stringify(hello));
  };
  ws.onmessage = async (event) => {
    try {
      if (typeof event.data !== "string") {
        const chunk = unpack(new Uint8Array(event.data));
        const kind = KINDS[chunk.type];
        result.bytes[kind] = (result.bytes[kind] || 0) + chunk.payload.length;
        if (chunk.type === ChunkType.MODEL) client.addModel(chunk);
        else if (chunk.type === ChunkType.END) {
          result.frames += 1;
          const now = performance.now();
          if (result.frames > 1 && now - last > 2000 / (pace || welcome.fps)) {
            result.stalls += 1;
            result.stall_gaps.push([result.frames - 1, Math.round(now - last)]);
          }
          last = now;
          client.onChunk(chunk).catch(fail);
        } else client.onChunk(chunk);
        return;
      }
      const message = JSON.parse(event.data);
      if (message.type === "welcome") {
        welcome = message;
        const { frames, fps, width, height, video } = message;
        result.welcome = { frames, fps, width, height, video, mode: message.mode };
        [canvas.width, canvas.height] = [message.width, message.height];
        const onFrame = (record) => shown(record, welcome, client);
        client = new PageClient(message, stage ? stage(message.width, message.height) : null, { theta, check, onFrame, onError: fail });
      } else if (message.type === "manifest") {
        ws.send(JSON.stringify(client.onManifest(message)));
      } else if (message.type === "accepted") {
        client.onAccepted(message);
      } else if (message.type === "error") {
        result.errors.push(`${message.code}: ${message.message}`);
        if (message.fatal) finish("error");
      } else if (message.type === "bye") {
        result.bye = message;
        await client.close();
        result.intervals = [...client.records.values()].map((r) => ({
          interval: r.interval, theta: r.theta, client: r.client, predicted_c: r.predictedC, measured_c: r.measuredC ?? null, crf: r.crf ?? null,
        }));
        result.full_ms = client.stage ? client.fullMs : null;
        showHud(welcome, client);
        finish("done");
        ws.close();
      }
    } catch (err) {
      fail(err);
      ws.close();
    }
  };
  ws.onerror = () => fail("the connection failed (a wrong token is refused before it opens)");
  steer(ws, () => client);
  slider(() => client);
}

// The Θ slider: the target the page's decisions aim at from the next interval on.
function slider(current) {
  const input = document.getElementById("theta");
  const shown = document.getElementById("theta-value");
  if (full) document.getElementById("target").style.display = "none";
  input.value = shown.textContent = theta;
  input.addEventListener("input", () => {
    theta = Number(input.value);
    shown.textContent = theta;
    const client = current();
    if (client) client.theta = theta;
  });
}

// The interactive camera: dragging orbits the scene's camera target, the wheel zooms.
// The page sends its camera to the server (a message every CAMERA_MS at most), which
// draws from it and stamps each frame with it; the page draws its set from each frame's
// stamped camera, so the layers line up. Without input the clip's camera plays.
// A timer paces the messages, not requestAnimationFrame: on a busy host the browser drew
// no animation frame for seconds, and a drag's camera went out after the stream's end.
const CAMERA_MS = 1000 / 30;

function steer(ws, current) {
  const view = document.getElementById("stage");
  let orbit = null;
  let dragging = false;
  let queued = false;
  let sentAt = -Infinity;
  const begin = () => {
    const client = current();
    if (!client?.lastState || !client.stage || !staging) return false;
    if (!orbit) orbit = staging.orbitOf(client.lastState.position, client.stage.spec.camera?.target ?? [0, 1, 0]);
    return true;
  };
  const send = () => {
    if (queued) return;
    queued = true;
    setTimeout(() => {
      queued = false;
      sentAt = performance.now();
      if (ws.readyState !== WebSocket.OPEN) return;
      const target = current().stage.spec.camera?.target ?? [0, 1, 0];
      ws.send(JSON.stringify({ type: "camera", ...staging.orbitView(target, orbit) }));
      result.camera_messages = (result.camera_messages || 0) + 1;
    }, Math.max(0, sentAt + CAMERA_MS - performance.now()));
  };
  // What the pointer did, in the result: a drag that moved nothing says why.
  const pointer = (result.pointer = { down: 0, moves: 0, unready: 0 });
  // A press held while the stream is not drawable yet (no frame state, no stage) still
  // drags from the first move that finds it: a press is one event, and one lost at an
  // unlucky moment lost the whole drag.
  view.addEventListener("pointerdown", (event) => {
    pointer.down += 1;
    dragging = true;
    view.setPointerCapture(event.pointerId);
  });
  view.addEventListener("pointerup", () => (dragging = false));
  view.addEventListener("pointermove", (event) => {
    if (!dragging) return;
    pointer.moves += 1;
    if (!begin()) {
      pointer.unready += 1;
      return;
    }
    orbit.azimuth -= 0.01 * event.movementX;
    orbit.elevation = Math.min(Math.max(orbit.elevation + 0.01 * event.movementY, -0.2), 1.4);
    send();
  });
  view.addEventListener("wheel", (event) => {
    event.preventDefault();
    if (!begin()) return;
    orbit.radius = Math.min(Math.max(orbit.radius * Math.exp(0.001 * event.deltaY), 0.5), 100);
    send();
  }, { passive: false });
}

// The scene's assets through three.js, before the session starts (building the stage
// compiles and times its draws: seconds the stream must not wait for). What loaded goes
// into the result; a split needs it to draw its set, a plain full cloud streams without.
async function load() {
  try {
    const [{ loadScene }, module] = await Promise.all([import("./scene.js"), import("./stage.js")]);
    const { Stage } = module;
    const scene = await loadScene(token);
    result.assets = Object.fromEntries(Object.entries(scene.assets).map(([id, a]) => [id, { joints: a.joints, morphs: a.morphs }]));
    const own = document.getElementById("stage");
    const build = (width, height) => {
      [own.width, own.height] = [width, height];
      return new Stage(scene, width, height, own);
    };
    let stage = build(scene.spec.width, scene.spec.height);
    staging = module;
    return (width, height) => {
      if (stage.size.width !== width || stage.size.height !== height) stage = build(width, height);
      own.style.display = "block"; // the stage's canvas is the view
      canvas.style.display = "none";
      return stage;
    };
  } catch (err) {
    result.assets_error = String(err);
    if (!full) fail(err);
    return null;
  }
}

load().then(run);
