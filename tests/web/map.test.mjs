// The browser's map decoder (src/revi/web/map.js) against packets the Python encoder
// wrote (tests/web/test_web.py writes them into $REVI_VECTORS and runs this file).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";

import { MapDecoder, MapError } from "../../src/revi/web/map.js";

const folder = process.env.REVI_VECTORS;
const vectors = folder ? JSON.parse(readFileSync(join(folder, "map.json"), "utf8")) : null;
const bytes = (b64) => new Uint8Array(Buffer.from(b64, "base64"));

test("every stream decodes to the maps it was coded from", { skip: !vectors }, () => {
  for (const stream of vectors.streams) {
    const decoder = new MapDecoder(stream.height, stream.width);
    stream.packets.forEach((packet, i) => {
      const { frame, map } = decoder.decode(bytes(packet));
      assert.equal(frame, stream.frames[i]);
      assert.deepEqual(map, bytes(stream.maps[i]), `${stream.name}, frame ${frame}`);
    });
  }
});

test("a packet out of place or damaged is refused, the decoder unchanged", { skip: !vectors }, () => {
  const stream = vectors.streams[0];
  const decoder = new MapDecoder(stream.height, stream.width);
  const packets = stream.packets.map(bytes);
  decoder.decode(packets[0]);
  assert.throws(() => decoder.decode(packets[2]), MapError, /predicts from frame/);
  const damaged = packets[1].slice();
  damaged[22] ^= 0xff;
  assert.throws(() => decoder.decode(damaged), /checksum/);
  assert.throws(() => new MapDecoder(stream.height + 1, stream.width).decode(packets[0]), /the stream is/);
  assert.deepEqual(decoder.decode(packets[1]).map, bytes(stream.maps[1]));
});
