// The binary half of the wire protocol for the browser (revi.stream.wire): one media chunk
// per WebSocket binary message, a 16-byte big-endian header (magic "RV", version, type,
// stream id, frame, payload length) and the payload. tests/web/wire.test.mjs checks it
// against chunks the Python code packed.

export const WIRE_VERSION = 1;
export const HEADER_BYTES = 16;
export const MAX_PAYLOAD = 64 << 20;
export const ChunkType = Object.freeze({ VIDEO: 1, MASK: 2, WEIGHTS: 3, SHADOW: 4, STATE: 5, END: 6, MODEL: 7 });
const NAMES = Object.fromEntries(Object.entries(ChunkType).map(([name, value]) => [value, name]));

export class ProtocolError extends Error {}

/** {type, stream, frame, payload (a view)} of one binary message (a Uint8Array). */
export function unpack(message) {
  if (message.length < HEADER_BYTES) {
    throw new ProtocolError(`truncated chunk: ${message.length} bytes, header needs ${HEADER_BYTES}`);
  }
  const view = new DataView(message.buffer, message.byteOffset, message.byteLength);
  if (message[0] !== 0x52 || message[1] !== 0x56) throw new ProtocolError("not a REVI chunk (magic)");
  if (message[2] !== WIRE_VERSION) {
    throw new ProtocolError(`wire version ${message[2]} is not supported (this is ${WIRE_VERSION})`);
  }
  const type = message[3];
  if (!NAMES[type]) throw new ProtocolError(`unknown chunk type ${type}`);
  const stream = view.getUint32(4);
  const frame = view.getUint32(8);
  const length = view.getUint32(12);
  if (length > MAX_PAYLOAD || message.length !== HEADER_BYTES + length) {
    throw new ProtocolError(
      `truncated ${NAMES[type]} chunk for frame ${frame}: header says ${length} bytes, ${message.length - HEADER_BYTES} arrived`,
    );
  }
  return { type, stream, frame, payload: message.subarray(HEADER_BYTES) };
}

/** The server's times in an END chunk's payload (ms after the frame was due on its clock),
 * or null for an empty payload. */
export function serverTimes(payload) {
  if (payload.length === 0) return null;
  if (payload.length !== 16) throw new ProtocolError(`END chunk of ${payload.length} bytes: the server's times take 16`);
  const view = new DataView(payload.buffer, payload.byteOffset, payload.byteLength);
  const [renderStartMs, renderEndMs, encodeEndMs, sendMs] = [0, 4, 8, 12].map((at) => view.getFloat32(at));
  return { renderStartMs, renderEndMs, encodeEndMs, sendMs };
}
