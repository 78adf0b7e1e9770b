// lbssd.mjs — the JavaScript API of lbssd's WASM module (core/wasm, built into web/lbssd.wasm).
//
// Works in Node ≥ 20 and in browsers; no dependencies. Usage:
//
//   import { load, Descriptors } from './lbssd.mjs';
//   const lb = await load();                       // fetches ./lbssd.wasm next to this file
//   const model = lb.loadModel(modelBytes);        // Uint8Array of a .lbssd file
//   const spectrum = lb.loadSpectrum(eigenvalues, rows); // Float32Array s, Float32Array n·s
//   const codes = model.encode(spectrum);          // Descriptors: n codes of model.bits bits
//   const { index, distance } = lb.match(codesA, codesB);  // Uint32Array each, top-1
//   const top = lb.topK(codesA, codesB, 5);        // { k, index, distance }, row-major n × k
//
// Conventions (those of lbssd-core):
// - eigenvalues: the shape's first s eigenvalues of L φ = λ M φ on the unit-area shape, ascending;
//   rows: row-major n × s entries of M-orthonormal eigenvectors (vertex v: rows[v·s .. v·s+s]).
// - Descriptors are stored as bytes, r/8 per vertex, in the core's serialised bit order: byte k,
//   bit j (LSB = 0) of a code is output unit 8k + j (for r = 64 that is the little-endian u64).
// - Matching ties go to the lowest database index; top-k lists are best first (distance, index).
// Every bad input throws: TypeError for a wrong type, RangeError for a bad size or parameter
// detected here, LbssdError (with .code and .codeName) for anything the module rejects. A call
// that throws returns nothing, so no wrong result can pass silently.

import { readWasmSource, instantiate } from './wasm-source.mjs';

/** Numeric error codes of the module (core/wasm/src/error.rs). */
export const ErrorCode = Object.freeze({
  OK: 0,
  TRUNCATED: 1,
  BAD_MAGIC: 2,
  UNSUPPORTED_VERSION: 3,
  CHECKSUM_MISMATCH: 4,
  MALFORMED: 5,
  INVALID_MODEL: 6,
  DIMENSION_MISMATCH: 7,
  NON_FINITE: 8,
  CAPACITY_EXCEEDED: 9,
  EMPTY: 10,
  OTHER_CORE: 11,
  BAD_HANDLE: 20,
  BAD_BUFFER: 21,
  OUT_OF_MEMORY: 22,
  BAD_ARGUMENT: 23,
});

const CODE_NAMES = Object.fromEntries(Object.entries(ErrorCode).map(([k, v]) => [v, k]));

/** The descriptor widths r (bits) a model may produce. */
export const SUPPORTED_BITS = Object.freeze([16, 32, 64, 128, 192, 256]);

/** Largest k of Lbssd.topK (the module serves every k ≤ 16 from one instantiation). */
export const MAX_TOP_K = 16;

/** An error reported by the WASM module: `code` is one of ErrorCode, `codeName` its name. */
export class LbssdError extends Error {
  constructor(message, code) {
    super(message);
    this.name = 'LbssdError';
    this.code = code;
    this.codeName = CODE_NAMES[code] ?? 'UNKNOWN';
  }
}

/**
 * Instantiates the module. `source`: a URL or path string (relative to this file), a URL, the
 * module bytes (ArrayBuffer or view), or a compiled WebAssembly.Module; default ./lbssd.wasm.
 * @returns {Promise<Lbssd>}
 */
export async function load(source) {
  const bytes = await readWasmSource(source, 'lbssd.wasm');
  return new Lbssd(await instantiate(bytes, {}));
}

function asBytes(data, what) {
  if (data instanceof Uint8Array) return data;
  if (data instanceof ArrayBuffer) return new Uint8Array(data);
  if (ArrayBuffer.isView(data)) return new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  throw new TypeError(`${what} must be a Uint8Array, ArrayBuffer or typed array, got ${typeof data}`);
}

function asF32(data, what) {
  if (!(data instanceof Float32Array)) {
    throw new TypeError(`${what} must be a Float32Array (the core's values are f32), got ${data?.constructor?.name ?? typeof data}`);
  }
  return data;
}

function checkBits(bits) {
  if (!SUPPORTED_BITS.includes(bits)) {
    throw new RangeError(`descriptor width ${bits} is not one of ${SUPPORTED_BITS.join(', ')}`);
  }
}

/** A set of binary descriptors: `count` codes of `bits` bits, `bits/8` bytes each, in `bytes`. */
export class Descriptors {
  /**
   * @param {number} bits descriptor width r (16, 32, 64, 128, 192 or 256)
   * @param {Uint8Array} bytes count · bits/8 bytes in the core's serialised order (not copied)
   */
  constructor(bits, bytes) {
    checkBits(bits);
    const b = asBytes(bytes, 'descriptor bytes');
    const size = bits / 8;
    if (b.length % size !== 0) {
      throw new RangeError(`descriptor bytes: ${b.length} is not a multiple of ${size} (${bits}-bit codes)`);
    }
    this.bits = bits;
    this.bytes = b;
    this.count = b.length / size;
    Object.freeze(this);
  }

  /** Bytes per code, bits / 8. */
  get codeBytes() {
    return this.bits / 8;
  }

  /** Bit `i` (output unit i) of code `v`, as 0 or 1. */
  bit(v, i) {
    if (!(Number.isInteger(v) && v >= 0 && v < this.count)) throw new RangeError(`vertex ${v} is out of 0..${this.count - 1}`);
    if (!(Number.isInteger(i) && i >= 0 && i < this.bits)) throw new RangeError(`bit ${i} is out of 0..${this.bits - 1}`);
    return (this.bytes[v * this.codeBytes + (i >> 3)] >> (i & 7)) & 1;
  }

  /** Code `v` as a lowercase hex string of its bytes in order (byte 0 first). */
  hex(v) {
    if (!(Number.isInteger(v) && v >= 0 && v < this.count)) throw new RangeError(`vertex ${v} is out of 0..${this.count - 1}`);
    const s = this.codeBytes;
    return Array.from(this.bytes.subarray(v * s, v * s + s), (x) => x.toString(16).padStart(2, '0')).join('');
  }
}

/** The loaded WASM module. Create with `load()`. */
export class Lbssd {
  #x;
  #decoder = new TextDecoder();

  constructor(instance) {
    this.#x = instance.exports;
    for (const name of ['memory', 'lbssd_alloc', 'lbssd_free', 'lbssd_model_load', 'lbssd_encode', 'lbssd_match', 'lbssd_top_k']) {
      if (!(name in this.#x)) throw new Error(`lbssd: the WASM module has no export ${name}`);
    }
  }

  /** The module's raw exports (for tests and diagnostics). */
  get exports() {
    return this.#x;
  }

  /** Number of live buffers and objects inside the module (0 when nothing is held). */
  liveCount() {
    return this.#x.lbssd_live_count();
  }

  #error() {
    const x = this.#x;
    const code = x.lbssd_error_code();
    const ptr = x.lbssd_error_message_ptr() >>> 0;
    const len = x.lbssd_error_message_len() >>> 0;
    const message = this.#decoder.decode(new Uint8Array(x.memory.buffer, ptr, len).slice());
    return new LbssdError(`lbssd: ${message}`, code);
  }

  /** Throws the module's last error when `ret` is negative; returns `ret` otherwise. */
  #check(ret) {
    if (ret < 0) throw this.#error();
    return ret;
  }

  #alloc(bytes) {
    const ptr = this.#x.lbssd_alloc(bytes) >>> 0;
    if (ptr === 0) throw this.#error();
    return ptr;
  }

  #free(ptr) {
    this.#check(this.#x.lbssd_free(ptr));
  }

  /** Copies `bytes` (Uint8Array) into a new module buffer; returns its address. */
  #copyIn(bytes) {
    const ptr = this.#alloc(bytes.length);
    new Uint8Array(this.#x.memory.buffer, ptr, bytes.length).set(bytes);
    return ptr;
  }

  #copyOut(ptr, bytes) {
    return new Uint8Array(this.#x.memory.buffer, ptr, bytes).slice();
  }

  /** Runs `fn(...addresses)` with module buffers holding copies of `inputs`, freeing them after. */
  #withBuffers(inputs, fn) {
    const ptrs = [];
    try {
      for (const b of inputs) ptrs.push(typeof b === 'number' ? this.#alloc(b) : this.#copyIn(b));
      return fn(...ptrs);
    } finally {
      for (const p of ptrs) this.#free(p);
    }
  }

  /**
   * Validates a `.lbssd` model file and loads it (the module keeps a copy).
   * @param {Uint8Array|ArrayBuffer} bytes
   * @returns {Model}
   * @throws {LbssdError} BAD_MAGIC, TRUNCATED, UNSUPPORTED_VERSION, CHECKSUM_MISMATCH, MALFORMED,
   *   INVALID_MODEL or NON_FINITE for a file the core rejects.
   */
  loadModel(bytes) {
    const b = asBytes(bytes, 'model bytes');
    const handle = this.#withBuffers([b], (p) => this.#check(this.#x.lbssd_model_load(p, b.length)));
    return new Model(this, handle);
  }

  /** @internal model dimension query */
  _modelDim(handle, what) {
    return this.#check(this.#x.lbssd_model_dim(handle, what));
  }

  /** @internal */
  _layerOutputs(handle, layer) {
    return this.#check(this.#x.lbssd_model_layer_outputs(handle, layer));
  }

  /** @internal */
  _release(handle) {
    this.#check(this.#x.lbssd_release(handle));
  }

  /**
   * Loads a shape's spectrum (copied into the module).
   * @param {Float32Array} eigenvalues s eigenvalues (unit-area shape, ascending)
   * @param {Float32Array} rows n · s eigenvector entries, row-major (vertex-major)
   * @returns {Spectrum}
   * @throws {TypeError} for non-Float32Array input; {LbssdError} EMPTY, DIMENSION_MISMATCH
   *   (rows not a multiple of s) or NON_FINITE (naming the first bad value).
   */
  loadSpectrum(eigenvalues, rows) {
    const e = asF32(eigenvalues, 'eigenvalues');
    const r = asF32(rows, 'rows');
    const handle = this.#withBuffers([asBytes(e), asBytes(r)], (pe, pr) =>
      this.#check(this.#x.lbssd_spectrum_load(pe, e.length, pr, r.length)),
    );
    return new Spectrum(this, handle, r.length / e.length, e.length);
  }

  /** @internal encode all vertices of a spectrum */
  _encode(modelHandle, bits, spectrum) {
    const bytes = spectrum.vertices * (bits / 8);
    return this.#withBuffers([bytes], (out) => {
      const n = this.#check(this.#x.lbssd_encode(modelHandle, spectrum.handle, out));
      return new Descriptors(bits, this.#copyOut(out, n * (bits / 8)));
    });
  }

  #matchArgs(queries, db) {
    if (!(queries instanceof Descriptors) || !(db instanceof Descriptors)) {
      throw new TypeError('queries and database must be Descriptors');
    }
    if (queries.bits !== db.bits) {
      throw new RangeError(`queries have ${queries.bits}-bit codes but the database has ${db.bits}-bit codes`);
    }
    if (db.count === 0) throw new RangeError('the database is empty');
  }

  /**
   * Top-1 Hamming matching: for each query its nearest database code (lowest index on ties).
   * @param {Descriptors} queries
   * @param {Descriptors} db
   * @returns {{index: Uint32Array, distance: Uint32Array}} one entry per query
   */
  match(queries, db) {
    this.#matchArgs(queries, db);
    const n = queries.count;
    return this.#withBuffers([queries.bytes, db.bytes, 4 * n, 4 * n], (q, d, oi, od) => {
      this.#check(this.#x.lbssd_match(queries.bits, q, n, d, db.count, oi, od));
      return {
        index: new Uint32Array(this.#copyOut(oi, 4 * n).buffer),
        distance: new Uint32Array(this.#copyOut(od, 4 * n).buffer),
      };
    });
  }

  /**
   * Top-k Hamming matching, 1 ≤ k ≤ MAX_TOP_K: for each query the k' = min(k, db.count) nearest
   * database codes, best first (distance, then lowest index).
   * @returns {{k: number, index: Uint32Array, distance: Uint32Array}} row-major queries × k'
   */
  topK(queries, db, k) {
    this.#matchArgs(queries, db);
    if (!(Number.isInteger(k) && k >= 1 && k <= MAX_TOP_K)) {
      throw new RangeError(`k must be an integer in 1..${MAX_TOP_K}, got ${k}`);
    }
    const n = queries.count;
    const kk = Math.min(k, db.count);
    return this.#withBuffers([queries.bytes, db.bytes, 4 * n * kk, 4 * n * kk], (q, d, oi, od) => {
      const used = this.#check(this.#x.lbssd_top_k(queries.bits, k, q, n, d, db.count, oi, od));
      if (used !== kk) throw new Error(`lbssd: module returned k' = ${used}, expected ${kk}`);
      return {
        k: kk,
        index: new Uint32Array(this.#copyOut(oi, 4 * n * kk).buffer),
        distance: new Uint32Array(this.#copyOut(od, 4 * n * kk).buffer),
      };
    });
  }

  /** CRC-32 (ISO-HDLC, the zlib CRC) of `bytes`, as an unsigned number. */
  crc32(bytes) {
    const b = asBytes(bytes, 'crc input');
    return this.#withBuffers([b], (p) => {
      const c = this.#x.lbssd_crc32(p, b.length);
      if (this.#x.lbssd_error_code() !== 0) throw this.#error();
      return c >>> 0;
    });
  }
}

/** A model loaded into the module. */
export class Model {
  #lb;
  #handle;
  constructor(lb, handle) {
    this.#lb = lb;
    this.#handle = handle;
    /** Descriptor width r in bits. */
    this.bits = lb._modelDim(handle, 0);
    /** Eigenpairs s per shape the model consumes. */
    this.eigenpairs = lb._modelDim(handle, 1);
    /** Spline bases m (the geometry vector's length). */
    this.bases = lb._modelDim(handle, 2);
    const layers = lb._modelDim(handle, 3);
    /** Widths [m, outputs of layer 1, …, r]. */
    this.widths = [this.bases];
    for (let i = 0; i < layers; i++) this.widths.push(lb._layerOutputs(handle, i));
  }

  /** One-line description, e.g. "64 bits, 300 eigenpairs, 150-100-80-64". */
  get summary() {
    return `${this.bits} bits, ${this.eigenpairs} eigenpairs, ${this.widths.join('-')}`;
  }

  #live() {
    if (this.#handle === 0) throw new Error('lbssd: this model was released');
    return this.#handle;
  }

  /**
   * Encodes every vertex of a spectrum: bit i of a code is 1 exactly when output unit i's
   * pre-activation is > 0 (the paper's Eq. 8).
   * @param {Spectrum} spectrum with exactly `eigenpairs` eigenpairs
   * @returns {Descriptors}
   * @throws {RangeError} when the spectrum's eigenpair count differs from the model's.
   */
  encode(spectrum) {
    if (!(spectrum instanceof Spectrum)) throw new TypeError('encode expects a Spectrum (from loadSpectrum)');
    if (spectrum.eigenpairs !== this.eigenpairs) {
      throw new RangeError(`the spectrum has ${spectrum.eigenpairs} eigenpairs but the model consumes exactly ${this.eigenpairs}`);
    }
    return this.#lb._encode(this.#live(), this.bits, spectrum);
  }

  /** Frees the module's copy of the model; the object is unusable afterwards. */
  release() {
    this.#lb._release(this.#live());
    this.#handle = 0;
  }
}

/** A spectrum loaded into the module. */
export class Spectrum {
  #lb;
  #handle;
  constructor(lb, handle, vertices, eigenpairs) {
    this.#lb = lb;
    this.#handle = handle;
    /** Number of vertices n. */
    this.vertices = vertices;
    /** Number of eigenpairs s. */
    this.eigenpairs = eigenpairs;
  }

  /** The module's handle (0 after release). */
  get handle() {
    if (this.#handle === 0) throw new Error('lbssd: this spectrum was released');
    return this.#handle;
  }

  /** Frees the module's copy of the spectrum. */
  release() {
    this.#lb._release(this.handle);
    this.#handle = 0;
  }
}
