// pack.mjs — reader of the web pack (.lbssdweb) written by lbssd_trainer::formats::web_pack.
//
// Layout (version 1, little-endian): magic "LBSSDWEB", version u16, flags u16 (0), section count
// u32, then 16-byte table entries (tag[4], offset u32 multiple of 8, length u32, CRC-32 u32), then
// the sections. META: UTF-8 JSON. MODL: a .lbssd model file. SHAP (≥ 1): n, f, s, name length
// (u32 each), name padded to 4, positions f32[n·3], faces u32[f·3], eigenvalues f32[s], rows
// f32[n·s] row-major. GTRU (optional): u32[n0], shape 0 → shape 1. Full spec: trainer/src/formats/web_pack.rs.

const MAGIC = 'LBSSDWEB';
/** The pack format version this reader understands. */
export const PACK_VERSION = 1;

let crcTable;
/** CRC-32 (ISO-HDLC, the zlib CRC) of a Uint8Array. */
export function crc32(bytes) {
  if (!crcTable) {
    crcTable = new Uint32Array(256);
    for (let n = 0; n < 256; n++) {
      let c = n;
      for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
      crcTable[n] = c >>> 0;
    }
  }
  let c = 0xffffffff;
  for (let i = 0; i < bytes.length; i++) c = crcTable[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

function fail(msg) {
  throw new Error(`web pack: ${msg}`);
}

/**
 * Parses and checks a pack. Arrays are views into `buffer` (no copies).
 * @param {ArrayBuffer} buffer
 * @returns {{meta: object, model: Uint8Array, shapes: Array<{name: string, positions: Float32Array,
 *   faces: Uint32Array, eigenvalues: Float32Array, rows: Float32Array, vertices: number,
 *   eigenpairs: number}>, groundTruth: Uint32Array|null}}
 * @throws {Error} on a bad magic, unknown version, malformed table, CRC mismatch, or missing
 *   required sections.
 */
export function readPack(buffer) {
  if (!(buffer instanceof ArrayBuffer)) throw new TypeError('readPack expects an ArrayBuffer');
  const bytes = new Uint8Array(buffer);
  const view = new DataView(buffer);
  if (bytes.length < 16 || new TextDecoder().decode(bytes.subarray(0, 8)) !== MAGIC) fail('not an lbssd web pack (bad magic)');
  const version = view.getUint16(8, true);
  if (version !== PACK_VERSION) fail(`unsupported version ${version} (this reader reads ${PACK_VERSION})`);
  if (view.getUint16(10, true) !== 0) fail('reserved flags are not zero');
  const count = view.getUint32(12, true);
  const tableEnd = 16 + 16 * count;
  if (tableEnd > bytes.length) fail('file too short for its section table');
  let meta = null;
  let model = null;
  let groundTruth = null;
  const shapes = [];
  for (let i = 0; i < count; i++) {
    const e = 16 + 16 * i;
    const tag = String.fromCharCode(...bytes.subarray(e, e + 4));
    const offset = view.getUint32(e + 4, true);
    const length = view.getUint32(e + 8, true);
    const crc = view.getUint32(e + 12, true);
    if (offset % 8 !== 0 || offset < tableEnd) fail(`section ${i} (${tag}) is misaligned or overlaps the table`);
    if (offset + length > bytes.length) fail(`section ${i} (${tag}) runs past the end of the file`);
    const body = bytes.subarray(offset, offset + length);
    if (crc32(body) !== crc) fail(`section ${i} (${tag}) is corrupted (CRC-32 mismatch)`);
    if (tag === 'META') {
      if (meta) fail('META is repeated');
      meta = JSON.parse(new TextDecoder().decode(body));
    } else if (tag === 'MODL') {
      if (model) fail('MODL is repeated');
      model = body;
    } else if (tag === 'SHAP') {
      shapes.push(readShape(buffer, offset, length));
    } else if (tag === 'GTRU') {
      if (groundTruth) fail('GTRU is repeated');
      if (length % 4 !== 0) fail('GTRU length is not a multiple of 4');
      groundTruth = new Uint32Array(buffer, offset, length / 4);
    }
  }
  if (!meta) fail('no META section');
  if (!model) fail('no MODL section');
  if (shapes.length === 0) fail('no SHAP section');
  if (groundTruth) {
    if (shapes.length < 2 || groundTruth.length !== shapes[0].vertices) fail('GTRU does not match shape 0');
    if (groundTruth.some((j) => j >= shapes[1].vertices)) fail('GTRU points past shape 1');
  }
  return { meta, model, shapes, groundTruth };
}

function readShape(buffer, offset, length) {
  const view = new DataView(buffer, offset, length);
  if (length < 16) fail('shape section too short');
  const [n, f, s, nameLen] = [0, 4, 8, 12].map((o) => view.getUint32(o, true));
  let at = offset + 16;
  const name = new TextDecoder().decode(new Uint8Array(buffer, at, Math.min(nameLen, length - 16)));
  at += Math.ceil(nameLen / 4) * 4;
  const end = offset + length;
  const take = (Type, count) => {
    if (at + 4 * count > end) fail(`shape "${name}" is truncated`);
    const a = new Type(buffer, at, count);
    at += 4 * count;
    return a;
  };
  const positions = take(Float32Array, 3 * n);
  const faces = take(Uint32Array, 3 * f);
  const eigenvalues = take(Float32Array, s);
  const rows = take(Float32Array, n * s);
  if (at !== end) fail(`shape "${name}" has trailing bytes`);
  if (faces.some((i) => i >= n)) fail(`shape "${name}" has a face index out of range`);
  return { name, positions, faces, eigenvalues, rows, vertices: n, eigenpairs: s };
}
