// The pose stream's decoder for the browser: a port of revi.codec.weights' frame packets
// (FrameDecoder), bit for bit. tests/web/weights.test.mjs checks it against packets the
// Python encoder wrote.
//
// A packet: a tag (0xA2) and the stream's packet count mod 256, one payload coded by
// LZMA's binary range coder (11-bit probabilities, shift 5) for every asset's latents of
// the frame, and a CRC-16 (CCITT, as Python's binascii.crc_hqx). The entry table (stream
// ids and latent counts) costs a bit when it is the last packet's; each entry is intra,
// delta or linear-predicted from its own past, its residuals exp-Golomb coded under a
// class of their running magnitude. Both ends carry that state from packet to packet.

import { crc32, crcHqx } from "./checksums.js";

const PROB_BITS = 11;
const MOVE_BITS = 5;
const TOP = 1 << 24;
const MAX_PREFIX = 24;
const FRAME_TAG = 0xa2;
const INTRA = 0;
const DELTA = 1;
const LINEAR = 2;
const CLASSES = 12;
const INTRA_CLASS = CLASSES - 1;
const SCALE_DECAY = 3;
const HALF = 1 << (PROB_BITS - 1);

export class WeightError extends Error {}

class RangeDecoder {
  constructor(data) {
    this.data = data;
    this.at = 0;
    this.range = 0xffffffff;
    this.code = 0;
    for (let i = 0; i < 4; i++) this.code = ((this.code << 8) | this.byte()) >>> 0;
  }

  byte() {
    if (this.at >= this.data.length) throw new WeightError("weight packet payload ends early");
    return this.data[this.at++];
  }

  bit(probs, i) {
    const bound = (this.range >>> PROB_BITS) * probs[i];
    let bit;
    if (this.code < bound) {
      this.range = bound;
      probs[i] += ((1 << PROB_BITS) - probs[i]) >> MOVE_BITS;
      bit = 0;
    } else {
      this.code -= bound;
      this.range -= bound;
      probs[i] -= probs[i] >> MOVE_BITS;
      bit = 1;
    }
    while (this.range < TOP) {
      this.range = (this.range << 8) >>> 0;
      this.code = ((this.code << 8) | this.byte()) >>> 0;
    }
    return bit;
  }
}

function contexts(classes = 1) {
  return {
    zero: new Array(classes).fill(HALF),
    sign: [HALF],
    prefix: Array.from({ length: classes }, () => new Array(MAX_PREFIX + 1).fill(HALF)),
    suffix: new Array(MAX_PREFIX + 1).fill(HALF),
  };
}

/** `d` integers, each under its magnitude class (default: class 0). */
function getValues(dec, ctx, d, classes = null) {
  const out = new Array(d).fill(0);
  for (let i = 0; i < d; i++) {
    const k = classes ? classes[i] : 0;
    if (!dec.bit(ctx.zero, k)) continue;
    const negative = dec.bit(ctx.sign, 0);
    let n = 0;
    while (n < MAX_PREFIX && dec.bit(ctx.prefix[k], n)) n++;
    let m = 1;
    for (let b = 0; b < n; b++) m = m * 2 + dec.bit(ctx.suffix, n);
    out[i] = negative ? -m : m;
  }
  return out;
}

const bitLength = (s) => (s === 0 ? 0 : 32 - Math.clz32(s));

/** One end of a pose stream: `steps` maps stream id -> its codebook's quantisation step. */
export class FrameDecoder {
  constructor(steps) {
    this.steps = new Map(Object.entries(steps).map(([i, st]) => [Number(i), Math.fround(st)]));
    this.history = new Map(); // stream id -> its last two quantised vectors
    this.scale = new Map(); // stream id -> per-latent running |residual|
    this.ctx = { ...contexts(CLASSES), mode: [HALF, HALF], table: [HALF] };
    this.table = [];
    this.count = 0;
  }

  classes(i, mode, d) {
    const scale = this.scale.get(i);
    if (mode === INTRA || !scale || scale.length !== d) return new Array(d).fill(INTRA_CLASS);
    return scale.map((s) => Math.min(bitLength(s), INTRA_CLASS));
  }

  update(i, mode, q, residual) {
    this.history.set(i, [...(this.history.get(i) || []).slice(-1), q]);
    let scale = this.scale.get(i);
    if (!scale || scale.length !== q.length) scale = new Array(q.length).fill(0);
    if (mode !== INTRA) {
      scale = scale.map((s, j) => s - (s >> SCALE_DECAY) + Math.min(Math.abs(residual[j]), 1 << 16));
    }
    this.scale.set(i, scale);
  }

  readTable(dec) {
    if (dec.bit(this.ctx.table, 0)) {
      const ctx = contexts();
      const count = getValues(dec, ctx, 1)[0];
      if (count < 0 || count > 255) throw new WeightError(`frame packet announces ${count} entries`);
      const flat = getValues(dec, ctx, 2 * count);
      const table = [];
      for (let j = 0; j < count; j++) table.push([flat[2 * j], flat[2 * j + 1]]);
      const bad = table.find(([i, d]) => !(i >= 0 && i <= 255 && d >= 0 && d <= 255));
      if (bad) throw new WeightError(`frame packet table entry out of range: stream, d = ${bad}`);
      this.table = table;
    }
    return this.table;
  }

  /** Map of stream id -> dequantised latents (an Array of Numbers) of the next packet (a
   * Uint8Array); `frame` names it in errors. */
  decode(packet, frame) {
    if (packet.length < 4) throw new WeightError(`frame packet truncated: ${packet.length} bytes`);
    const body = packet.subarray(0, packet.length - 2);
    const crc = packet[packet.length - 2] | (packet[packet.length - 1] << 8);
    if (body[0] !== FRAME_TAG) throw new WeightError("not a REVI frame packet (bad tag or version)");
    if (crcHqx(body) !== crc) throw new WeightError(`frame packet for frame ${frame} is corrupt (CRC mismatch)`);
    if (body[1] !== (this.count & 0xff)) {
      throw new WeightError(`frame ${frame}: packet ${body[1]} of the stream where ${this.count & 0xff} was due`);
    }
    const dec = new RangeDecoder(body.subarray(2));
    this.count++;
    const table = this.readTable(dec);
    const unknown = table.map(([i]) => i).filter((i) => !this.steps.has(i));
    if (unknown.length) throw new WeightError(`frame packet for streams without a codebook: ${unknown}`);
    const present = new Set(table.map(([i]) => i));
    for (const gone of [...this.history.keys()]) {
      if (!present.has(gone)) {
        this.history.delete(gone);
        this.scale.delete(gone);
      }
    }
    const out = new Map();
    for (const [i, d] of table) {
      let mode = INTRA;
      if (dec.bit(this.ctx.mode, 0)) mode = dec.bit(this.ctx.mode, 1) ? LINEAR : DELTA;
      const residual = getValues(dec, this.ctx, d, this.classes(i, mode, d));
      const history = this.history.get(i) || [];
      const need = mode === INTRA ? 0 : mode === DELTA ? 1 : 2;
      if (need && (history.length < need || history.slice(-need).some((h) => h.length !== d))) {
        throw new WeightError(`stream ${i}, frame ${frame} is predicted from frames the decoder does not have`);
      }
      let q = residual;
      if (mode === DELTA) q = residual.map((r, j) => r + history[history.length - 1][j]);
      if (mode === LINEAR) {
        const [a, b] = history.slice(-2);
        q = residual.map((r, j) => r + 2 * b[j] - a[j]);
      }
      this.update(i, mode, q, residual);
      const step = this.steps.get(i);
      out.set(i, q.map((v) => v * step));
    }
    return out;
  }
}

const WEIGHT_HEADER_BYTES = 18; // "RW", version, mode, d (u16), step (f32), frame, length

/** One stream of per-stream packets (revi.codec.weights.WeightDecoder): the STATE
 * stream's camera and lights. Each packet: an 18-byte header, the values (intra, or delta
 * from the last packet's) coded as the frame packets' are with fresh contexts, a CRC-32. */
export class WeightDecoder {
  constructor() {
    this.previous = null;
  }

  /** {values (an Array of Numbers), frame} of a packet (a Uint8Array). */
  decode(packet) {
    if (packet.length < WEIGHT_HEADER_BYTES + 4) throw new WeightError(`weight packet truncated: ${packet.length} bytes`);
    const view = new DataView(packet.buffer, packet.byteOffset, packet.byteLength);
    const body = packet.subarray(0, packet.length - 4);
    const crc = view.getUint32(packet.length - 4, true);
    if (packet[0] !== 0x52 || packet[1] !== 0x57 || packet[2] !== 1) {
      throw new WeightError("not a REVI weight packet (bad magic or version)");
    }
    const mode = packet[3];
    const d = view.getUint16(4, true);
    const step = view.getFloat32(6, true);
    const frame = view.getUint32(10, true);
    const length = view.getUint32(14, true);
    if (body.length !== WEIGHT_HEADER_BYTES + length) {
      throw new WeightError(`weight packet truncated: payload ${body.length - WEIGHT_HEADER_BYTES} of ${length}`);
    }
    if (crc32(body) !== crc) throw new WeightError(`weight packet for frame ${frame} is corrupt (CRC mismatch)`);
    let q = getValues(new RangeDecoder(body.subarray(WEIGHT_HEADER_BYTES)), contexts(), d);
    if (mode === DELTA) {
      if (!this.previous || this.previous.length !== d) {
        throw new WeightError(`frame ${frame} is a delta but the previous frame is missing`);
      }
      q = q.map((v, j) => v + this.previous[j]);
    }
    this.previous = q;
    return { values: q.map((v) => v * step), frame };
  }
}

/** The STATE stream's vector as the view it is (revi.codec.state): the camera's position
 * and rotation (a unit quaternion x, y, z, w), and each light's x, y, z, intensity. */
export function stateFromVector(values, lights) {
  if (values.length !== 7 + 4 * lights || !values.every(Number.isFinite)) {
    throw new WeightError(`state vector has ${values.length} numbers, expected ${7 + 4 * lights}`);
  }
  const rest = values.slice(7);
  return {
    position: values.slice(0, 3),
    quaternion: values.slice(3, 7),
    lights: Array.from({ length: lights }, (_, i) => rest.slice(4 * i, 4 * i + 4)),
  };
}
