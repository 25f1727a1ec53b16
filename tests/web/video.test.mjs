// The browser's video helpers (src/revi/web/video.js) against the server's H.264 as the
// Python encoder writes it (tests/web/test_web.py writes it into $REVI_VECTORS).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { VideoError, codecString, nalTypes } from "../../src/revi/web/video.js";

const folder = process.env.REVI_VECTORS;
const vectors = folder ? JSON.parse(readFileSync(join(folder, "video.json"), "utf8")) : null;
const bytes = (b64) => new Uint8Array(Buffer.from(b64, "base64"));

test("keyframes and the codec string are read from the access units", { skip: !vectors }, () => {
  const units = vectors.units.map(bytes);
  // A keyframe is an IDR (type 5) with its parameter sets (SPS 7, PPS 8); others are not.
  assert.deepEqual(units.map((u) => nalTypes(u).includes(5)), vectors.keys);
  assert.ok(nalTypes(units[0]).includes(7) && nalTypes(units[0]).includes(8));
  const hex = (b) => b.toString(16).padStart(2, "0");
  assert.match(codecString(units[0]), new RegExp(`^avc1\\.${hex(vectors.profile)}..${hex(vectors.level)}$`));
  assert.throws(() => codecString(units[1]), VideoError);
});
