// A dynamic asset's codebook for the browser: what a MODEL chunk carries (revi.compaction
// .codebook.Codebook.to_bytes), read and applied as the Python client does. A codebook is
// an uncompressed .npz (np.savez): `model` (the PCA model, itself such an .npz of `mean`,
// `scale` and `components`), `step`, `d` and `tolerance_m`. Its weights for latents y are
// (y @ components[:len(y)]) * scale + mean. tests/web/codebook.test.mjs checks it against
// codebooks and weights the Python code wrote.
//
// Only stored (uncompressed) members are read, every size checked against the bytes there
// are, so a hostile chunk costs no more than its own size.

export class CodebookError extends Error {}

const le = (bytes) => new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
const text = (bytes) => new TextDecoder().decode(bytes);

/** The members of a zip archive of stored entries: name -> bytes (views, not copies). */
export function readZip(bytes) {
  const view = le(bytes);
  // The end of central directory record: the last 22 bytes (np.savez writes no comment).
  const end = bytes.length - 22;
  if (end < 0 || view.getUint32(end, true) !== 0x06054b50) throw new CodebookError("not a zip archive");
  const count = view.getUint16(end + 10, true);
  let at = view.getUint32(end + 16, true);
  const members = new Map();
  for (let i = 0; i < count; i++) {
    if (at + 46 > end || view.getUint32(at, true) !== 0x02014b50) throw new CodebookError("zip directory is corrupt");
    const method = view.getUint16(at + 10, true);
    const size = view.getUint32(at + 20, true);
    const stored = view.getUint32(at + 24, true);
    const nameLength = view.getUint16(at + 28, true);
    const extra = view.getUint16(at + 30, true);
    const comment = view.getUint16(at + 32, true);
    const local = view.getUint32(at + 42, true);
    const name = text(bytes.subarray(at + 46, at + 46 + nameLength));
    if (method !== 0 || size !== stored) throw new CodebookError(`${name}: only stored members are read`);
    if (local + 30 > end || view.getUint32(local, true) !== 0x04034b50) throw new CodebookError(`${name}: bad local header`);
    const start = local + 30 + view.getUint16(local + 26, true) + view.getUint16(local + 28, true);
    if (start + size > end) throw new CodebookError(`${name}: runs past the archive`);
    members.set(name, bytes.subarray(start, start + size));
    at += 46 + nameLength + extra + comment;
  }
  return members;
}

const DTYPES = { "<f8": Float64Array, "<f4": Float32Array, "<i8": BigInt64Array, "|u1": Uint8Array };

/** {shape, data (in C order)} of a .npy file (little-endian float64/float32/int64/uint8;
 * a Fortran-ordered 2-D array, as scikit-learn's PCA components are, is reordered). */
export function readNpy(bytes) {
  if (bytes.length < 10 || bytes[0] !== 0x93 || text(bytes.subarray(1, 6)) !== "NUMPY") {
    throw new CodebookError("not a .npy array");
  }
  const major = bytes[6];
  const view = le(bytes);
  const headerLength = major === 1 ? view.getUint16(8, true) : view.getUint32(8, true);
  const offset = (major === 1 ? 10 : 12) + headerLength;
  if (offset > bytes.length) throw new CodebookError(".npy header runs past the array");
  const header = text(bytes.subarray(major === 1 ? 10 : 12, offset));
  const descr = /'descr':\s*'([^']+)'/.exec(header)?.[1];
  const fortran = /'fortran_order':\s*(True|False)/.exec(header)?.[1];
  const shapeText = /'shape':\s*\(([^)]*)\)/.exec(header)?.[1];
  const Type = DTYPES[descr];
  const shape = (shapeText ?? "").split(",").map((s) => s.trim()).filter(Boolean).map(Number);
  const columnMajor = fortran === "True" && shape.length > 1;
  if (!Type || !fortran || shapeText === undefined || (columnMajor && shape.length !== 2)) {
    throw new CodebookError(`.npy array of ${descr}, shape (${shapeText}): not read`);
  }
  const count = shape.reduce((a, b) => a * b, 1);
  if (offset + count * Type.BYTES_PER_ELEMENT !== bytes.length) throw new CodebookError(".npy array size does not match its shape");
  const copy = bytes.slice(offset); // aligned, for the typed array
  const data = new Type(copy.buffer, 0, count);
  if (!columnMajor) return { shape, data };
  const [rows, cols] = shape;
  const ordered = new Type(count);
  for (let i = 0; i < rows; i++) for (let j = 0; j < cols; j++) ordered[i * cols + j] = data[j * rows + i];
  return { shape, data: ordered };
}

function scalar(members, name) {
  const member = members.get(`${name}.npy`);
  if (!member) throw new CodebookError(`not a codebook: no ${name}`);
  const { shape, data } = readNpy(member);
  if (shape.length !== 0) throw new CodebookError(`not a codebook: ${name} is not a scalar`);
  return Number(data[0]);
}

export class Codebook {
  /** The codebook of a MODEL chunk's payload (a Uint8Array); `dims`: the asset's weight
   * count, when known (the welcome's), which its model must have. */
  static fromBytes(bytes, dims = null) {
    const outer = readZip(bytes);
    const model = outer.get("model.npy");
    if (!model) throw new CodebookError("not a codebook: no model");
    const inner = readZip(readNpy(model).data);
    const array = (name) => {
      const member = inner.get(`${name}.npy`);
      if (!member) throw new CodebookError(`not a PCA model: no ${name}`);
      return readNpy(member);
    };
    const mean = array("mean");
    const scale = array("scale");
    const components = array("components");
    const n = mean.shape[0];
    const consistent =
      mean.shape.length === 1 && scale.shape.length === 1 && scale.shape[0] === n &&
      components.shape.length === 2 && components.shape[1] === n;
    if (!consistent || (dims !== null && n !== dims)) throw new CodebookError("not a PCA model: inconsistent shapes");
    const book = new Codebook();
    book.mean = Float64Array.from(mean.data);
    book.scale = Float64Array.from(scale.data);
    book.components = Float64Array.from(components.data);
    book.dMax = components.shape[0];
    book.n = n;
    book.step = scalar(outer, "step");
    book.d = scalar(outer, "d");
    book.toleranceM = scalar(outer, "tolerance_m");
    if (!(book.step > 0 && book.d >= 1 && book.d <= book.dMax)) throw new CodebookError("not a codebook: step or d");
    return book;
  }

  /** The asset's weights (Float64Array of n) for latents `y` (at most dMax of them). */
  weights(y) {
    if (y.length > this.dMax) throw new CodebookError(`${y.length} latents, the model has ${this.dMax}`);
    const out = new Float64Array(this.n);
    for (let j = 0; j < this.n; j++) {
      let sum = 0;
      for (let k = 0; k < y.length; k++) sum += y[k] * this.components[k * this.n + j];
      out[j] = sum * this.scale[j] + this.mean[j];
    }
    return out;
  }
}
