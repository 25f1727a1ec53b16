// The browser's chunk reader (src/revi/web/wire.js) against chunks the Python code packed
// (tests/web/test_web.py writes them into $REVI_VECTORS and runs this file).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { ProtocolError, serverTimes, unpack } from "../../src/revi/web/wire.js";

const folder = process.env.REVI_VECTORS;
const vectors = folder ? JSON.parse(readFileSync(join(folder, "wire.json"), "utf8")) : null;
const bytes = (b64) => new Uint8Array(Buffer.from(b64, "base64"));

test("chunks unpack as the Python side packed them; bad ones are named", { skip: !vectors }, () => {
  for (const want of vectors.chunks) {
    const chunk = unpack(bytes(want.message));
    assert.deepEqual([chunk.type, chunk.stream, chunk.frame], [want.type, want.stream, want.frame]);
    assert.deepEqual(chunk.payload, bytes(want.payload));
  }
  const times = serverTimes(unpack(bytes(vectors.end)).payload);
  assert.deepEqual(Object.values(times), vectors.times);
  const good = bytes(vectors.chunks[0].message);
  assert.throws(() => unpack(good.subarray(0, 10)), ProtocolError, /truncated chunk/);
  assert.throws(() => unpack(good.subarray(0, good.length - 1)), /header says/);
  const unknown = good.slice();
  unknown[3] = 9;
  assert.throws(() => unpack(unknown), /unknown chunk type 9/);
});
