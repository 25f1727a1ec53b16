// The exact map's decoder for the browser: a port of src/revi/codec/_bilevel.c's decoding
// and of revi.codec.mask's packet (version 3), bit for bit. tests/web/map.test.mjs checks
// it against packets the Python encoder wrote.
//
// A packet: a 20-byte little-endian header (magic "RM", version, frame, height, width,
// flags, the frame it predicts from, the CRC-32 of the map), then the pixels in raster
// order, range-coded with a probability adapted per context of 15 pixels (JBIG's
// three-line template and five of the previous frame's map).

import { crc32 } from "./checksums.js";

export const CONTEXT_BITS = 15;
export const CONTEXTS = 1 << CONTEXT_BITS;
export const HEADER_BYTES = 20;
export const VERSION = 3;
export const SET = 1; // some pixel is set: the coded map follows
export const INTER = 2; // predicted from the map of the reference frame

const PROB_ONE = 65536;
const PROB_MIN = 32;
const COUNT_LIMIT = 30;
const TOP = 1 << 24;
const PAD = 2; // zero columns each side, zero rows on top (and one below)

export class MapError extends Error {}

/** A model before any frame: every context at one half. */
export function freshModel() {
  return new Uint32Array(CONTEXTS);
}

function probOf(state) {
  const p = state & 0xffff;
  return p ? p : PROB_ONE / 2;
}

function adapted(state, bit) {
  let p = probOf(state);
  let n = state >>> 16;
  const step = n + 2;
  if (bit) p -= Math.floor(p / step);
  else p += Math.floor((PROB_ONE - p) / step);
  if (p < PROB_MIN) p = PROB_MIN;
  if (p > PROB_ONE - PROB_MIN) p = PROB_ONE - PROB_MIN;
  if (n < COUNT_LIMIT) n++;
  return ((n << 16) | p) >>> 0;
}

function padded(image, h, w) {
  const pw = w + 2 * PAD;
  const out = new Uint8Array((h + PAD + 1) * pw);
  if (image) {
    for (let y = 0; y < h; y++) {
      for (let x = 0; x < w; x++) out[(y + PAD) * pw + x + PAD] = image[y * w + x] ? 1 : 0;
    }
  }
  return out;
}

/** The h*w bytes of 0/1 coded in `data`, from `model` (updated) and the previous map
 * (h*w bytes, or null for an intra frame). */
export function decodeBits(data, model, previous, h, w) {
  const pw = w + 2 * PAD;
  const cur = padded(null, h, w);
  const before = padded(previous, h, w);
  const out = new Uint8Array(h * w);
  let at = 0;
  const next = () => (at < data.length ? data[at++] : 0);
  let range = 0xffffffff;
  let code = 0;
  for (let i = 0; i < 4; i++) code = ((code << 8) | next()) >>> 0;
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const c = (y + PAD) * pw + x + PAD;
      const up1 = c - pw;
      const up2 = c - 2 * pw;
      const ctx =
        cur[up2 - 1] |
        (cur[up2] << 1) |
        (cur[up2 + 1] << 2) |
        (cur[up1 - 2] << 3) |
        (cur[up1 - 1] << 4) |
        (cur[up1] << 5) |
        (cur[up1 + 1] << 6) |
        (cur[up1 + 2] << 7) |
        (cur[c - 2] << 8) |
        (cur[c - 1] << 9) |
        (before[c] << 10) |
        (before[c - 1] << 11) |
        (before[c + 1] << 12) |
        (before[c - pw] << 13) |
        (before[c + pw] << 14);
      const state = model[ctx];
      const bound = (range >>> 16) * probOf(state);
      let bit;
      if (code < bound) {
        range = bound;
        bit = 0;
      } else {
        code -= bound;
        range -= bound;
        bit = 1;
      }
      model[ctx] = adapted(state, bit);
      while (range < TOP) {
        range = (range << 8) >>> 0;
        code = ((code << 8) | next()) >>> 0;
      }
      cur[c] = bit;
      out[y * w + x] = bit;
    }
  }
  return out;
}

/** One end of a map stream: decodes its packets in order, as revi.codec.mask does. */
export class MapDecoder {
  constructor(height, width) {
    this.height = height;
    this.width = width;
    this.model = freshModel();
    this.previous = null; // the last map, h*w bytes of 0/1
    this.frame = null; // its frame
  }

  /** {frame, map (Uint8Array of h*w 0/1)} of a packet (a Uint8Array); a MapError when it
   * is not one of this stream, and then the decoder is as it was. */
  decode(packet) {
    if (packet.length < HEADER_BYTES) throw new MapError(`mask packet truncated: ${packet.length} bytes`);
    const view = new DataView(packet.buffer, packet.byteOffset, packet.byteLength);
    if (packet[0] !== 0x52 || packet[1] !== 0x4d || packet[2] !== VERSION) {
      throw new MapError("not a REVI mask packet (bad magic or version)");
    }
    const frame = view.getUint32(3, true);
    const h = view.getUint16(7, true);
    const w = view.getUint16(9, true);
    const flags = packet[11];
    const ref = view.getUint32(12, true);
    const crc = view.getUint32(16, true);
    if (h !== this.height || w !== this.width) {
      throw new MapError(`mask packet of ${w}x${h}, the stream is ${this.width}x${this.height}`);
    }
    const body = packet.subarray(HEADER_BYTES);
    if (flags & ~(SET | INTER) || (!(flags & SET) && body.length)) {
      throw new MapError(`mask packet for frame ${frame} is corrupt (bad flag or length)`);
    }
    const inter = Boolean(flags & INTER);
    if (inter && ref !== this.frame) {
      throw new MapError(
        `mask packet for frame ${frame} predicts from frame ${ref}; the last map decoded is ${this.frame}`,
      );
    }
    const model = inter ? this.model.slice() : freshModel();
    const previous = inter ? this.previous : null;
    const map = flags & SET ? decodeBits(body, model, previous, h, w) : new Uint8Array(h * w);
    if (crc32(map) !== crc) throw new MapError(`mask packet for frame ${frame} is corrupt (checksum)`);
    this.model = model;
    this.previous = map;
    this.frame = frame;
    return { frame, map };
  }
}
