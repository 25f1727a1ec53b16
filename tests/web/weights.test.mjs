// The browser's pose-stream decoder (src/revi/web/weights.js) against packets the Python
// encoder wrote (tests/web/test_web.py writes them into $REVI_VECTORS and runs this file).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { FrameDecoder, WeightDecoder, WeightError, stateFromVector } from "../../src/revi/web/weights.js";

const folder = process.env.REVI_VECTORS;
const vectors = folder ? JSON.parse(readFileSync(join(folder, "weights.json"), "utf8")) : null;
const bytes = (b64) => new Uint8Array(Buffer.from(b64, "base64"));
const states = folder ? JSON.parse(readFileSync(join(folder, "state.json"), "utf8")) : null;

test("the state stream decodes to the camera and lights the Python decoder gives", { skip: !states }, () => {
  const decoder = new WeightDecoder();
  states.packets.forEach((packet, f) => {
    const { values, frame } = decoder.decode(bytes(packet));
    assert.equal(frame, states.first_frame + f);
    assert.deepEqual(values, states.states[f]);
    const view = stateFromVector(values, states.lights);
    assert.equal(view.lights.length, 2);
    assert.ok(Math.abs(Math.hypot(...view.quaternion) - 1) < 1e-3);
  });
  const fresh = new WeightDecoder();
  assert.throws(() => fresh.decode(bytes(states.packets[1])), /previous frame is missing/);
  assert.throws(() => stateFromVector([1, 2, 3], 2), /expected 15/);
});

test("every packet decodes to the latents the Python decoder gives", { skip: !vectors }, () => {
  const decoder = new FrameDecoder(vectors.steps);
  vectors.packets.forEach((packet, f) => {
    const got = decoder.decode(bytes(packet), f);
    const want = vectors.latents[f];
    assert.deepEqual([...got.keys()].sort((a, b) => a - b), Object.keys(want).map(Number));
    for (const [i, values] of Object.entries(want)) assert.deepEqual(got.get(Number(i)), values, `frame ${f}, stream ${i}`);
  });
});

test("a packet lost, damaged or for an unknown stream is a clear error", { skip: !vectors }, () => {
  const packets = vectors.packets.map(bytes);
  const decoder = new FrameDecoder(vectors.steps);
  decoder.decode(packets[0], 0);
  assert.throws(() => decoder.decode(packets[2], 2), WeightError, /was due/);
  const damaged = packets[1].slice();
  damaged[3] ^= 0x40;
  assert.throws(() => new FrameDecoder(vectors.steps).decode(damaged, 1), /CRC mismatch/);
  assert.throws(() => new FrameDecoder({ 0: 0.1 }).decode(packets[0], 0), /without a codebook/);
});
