// Readers of the native CLI's outputs the web tests compare against: `.spec` (lbssd spectrum),
// `.codes` (lbssd encode) and float64 `.npy` (lbssd encode --pre-activations). Layouts:
// trainer/geometry/src/spectrum/file.rs, trainer/src/formats/codes.rs, NumPy's format 1.0.

/** A `.spec` file's header fields and eigenvalues (the eigenvectors are not read). */
export function readSpec(buf) {
  const b = new Uint8Array(buf);
  const v = new DataView(b.buffer, b.byteOffset, b.byteLength);
  if (new TextDecoder().decode(b.subarray(0, 8)) !== 'LBSSDSPC') throw new Error('not a .spec file');
  const n = Number(v.getBigUint64(16, true));
  const k = Number(v.getBigUint64(24, true));
  const values = new Float64Array(k);
  for (let j = 0; j < k; j++) values[j] = v.getFloat64(80 + 8 * j, true);
  return { n, k, areaScale: v.getFloat64(32, true), checksum: v.getBigUint64(40, true), maxResidual: v.getFloat64(56, true), values };
}

/** A `.codes` file: { bits, count, bytes } with the codes in the core's serialised order. */
export function readCodes(buf) {
  const b = new Uint8Array(buf);
  const v = new DataView(b.buffer, b.byteOffset, b.byteLength);
  if (new TextDecoder().decode(b.subarray(0, 8)) !== 'LBSSDCOD') throw new Error('not a .codes file');
  const bits = v.getUint16(10, true);
  const count = v.getUint32(12, true);
  return { bits, count, bytes: b.slice(20, 20 + (count * bits) / 8) };
}

/** A 2-D `<f8` `.npy` (either order): { shape, at(i, j) }. */
export function readNpy(buf) {
  const b = new Uint8Array(buf);
  const v = new DataView(b.buffer, b.byteOffset, b.byteLength);
  if (b[0] !== 0x93 || new TextDecoder().decode(b.subarray(1, 6)) !== 'NUMPY') throw new Error('not a .npy file');
  const major = b[6];
  const hlen = major === 1 ? v.getUint16(8, true) : v.getUint32(8, true);
  const start = (major === 1 ? 10 : 12) + hlen;
  const header = new TextDecoder().decode(b.subarray(major === 1 ? 10 : 12, start));
  if (!header.includes("'descr': '<f8'")) throw new Error(`unsupported .npy dtype: ${header}`);
  const fortran = header.includes("'fortran_order': True");
  const shape = header.match(/'shape': \((\d+), (\d+)\)/).slice(1).map(Number);
  const [r, c] = shape;
  const at = (i, j) => v.getFloat64(start + 8 * (fortran ? j * r + i : i * c + j), true);
  return { shape, at };
}
