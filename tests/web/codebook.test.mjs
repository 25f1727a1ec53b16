// The browser's codebook (src/revi/web/codebook.js) against a codebook and weights the
// Python code wrote (tests/web/test_web.py writes them into $REVI_VECTORS).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { Codebook, CodebookError } from "../../src/revi/web/codebook.js";

const folder = process.env.REVI_VECTORS;
const vectors = folder ? JSON.parse(readFileSync(join(folder, "codebook.json"), "utf8")) : null;
const bytes = (b64) => new Uint8Array(Buffer.from(b64, "base64"));

test("a codebook's weights are the Python codebook's", { skip: !vectors }, () => {
  const book = Codebook.fromBytes(bytes(vectors.codebook), vectors.dims);
  assert.equal(book.d, vectors.d);
  assert.equal(book.step, vectors.step);
  vectors.latents.forEach((y, f) => {
    const got = book.weights(y);
    const want = vectors.weights[f];
    assert.equal(got.length, want.length);
    want.forEach((w, j) => assert.ok(Math.abs(got[j] - w) <= 1e-12 * (1 + Math.abs(w)), `frame ${f}, weight ${j}: ${got[j]} != ${w}`));
  });
});

test("what is not a codebook is a clear error", { skip: !vectors }, () => {
  const good = bytes(vectors.codebook);
  assert.throws(() => Codebook.fromBytes(good, vectors.dims + 1), CodebookError, /inconsistent shapes/);
  assert.throws(() => Codebook.fromBytes(good.subarray(0, good.length - 5)), CodebookError, /not a zip/);
  assert.throws(() => Codebook.fromBytes(bytes(vectors.deflated)), CodebookError, /only stored members/);
  const cut = good.slice();
  new DataView(cut.buffer).setUint32(cut.length - 6, 0x7fffffff, true); // the directory's offset
  assert.throws(() => Codebook.fromBytes(cut), CodebookError);
});
