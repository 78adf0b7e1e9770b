// Type declarations of lbssd.mjs, the JS API of the core WASM module (lbssd.wasm).
// Conventions: eigenvalues of the unit-area shape, ascending; rows row-major n × s of
// M-orthonormal eigenvectors; descriptors r/8 bytes per vertex in the core's serialised bit
// order (byte k, bit j is output unit 8k + j); matching ties go to the lowest index.

/** Numeric error codes of the module (core/wasm/src/error.rs). */
export declare const ErrorCode: Readonly<{
  OK: 0;
  TRUNCATED: 1;
  BAD_MAGIC: 2;
  UNSUPPORTED_VERSION: 3;
  CHECKSUM_MISMATCH: 4;
  MALFORMED: 5;
  INVALID_MODEL: 6;
  DIMENSION_MISMATCH: 7;
  NON_FINITE: 8;
  CAPACITY_EXCEEDED: 9;
  EMPTY: 10;
  OTHER_CORE: 11;
  BAD_HANDLE: 20;
  BAD_BUFFER: 21;
  OUT_OF_MEMORY: 22;
  BAD_ARGUMENT: 23;
}>;

/** The descriptor widths r (bits) a model may produce. */
export declare const SUPPORTED_BITS: readonly [16, 32, 64, 128, 192, 256];

/** Largest k of Lbssd.topK. */
export declare const MAX_TOP_K: 16;

/** An error reported by the WASM module. */
export declare class LbssdError extends Error {
  constructor(message: string, code: number);
  /** One of ErrorCode. */
  readonly code: number;
  /** Its name, e.g. "CHECKSUM_MISMATCH". */
  readonly codeName: string;
}

/** Module bytes, a URL or path relative to lbssd.mjs, or a compiled module. */
export type WasmSource = string | URL | ArrayBuffer | ArrayBufferView | WebAssembly.Module;

/** Instantiates the module (default: ./lbssd.wasm next to lbssd.mjs). */
export declare function load(source?: WasmSource): Promise<Lbssd>;

/** `count` binary descriptors of `bits` bits, `bits/8` bytes each. */
export declare class Descriptors {
  constructor(bits: number, bytes: Uint8Array | ArrayBuffer | ArrayBufferView);
  readonly bits: number;
  readonly bytes: Uint8Array;
  readonly count: number;
  /** Bytes per code, bits / 8. */
  readonly codeBytes: number;
  /** Bit `i` (output unit i) of code `v`, 0 or 1. */
  bit(v: number, i: number): 0 | 1;
  /** Code `v` as lowercase hex of its bytes, byte 0 first. */
  hex(v: number): string;
}

/** Top-1 matches: one entry per query. */
export interface Matches {
  index: Uint32Array;
  distance: Uint32Array;
}

/** Top-k matches, row-major queries × k, best first. */
export interface TopK extends Matches {
  k: number;
}

/** The loaded module. */
export declare class Lbssd {
  /** The module's raw exports. */
  readonly exports: WebAssembly.Exports;
  /** Live buffers and objects inside the module. */
  liveCount(): number;
  /** Validates and loads a .lbssd model file. @throws LbssdError */
  loadModel(bytes: Uint8Array | ArrayBuffer): Model;
  /** Loads a spectrum: s eigenvalues and n·s row-major eigenvector entries. @throws LbssdError */
  loadSpectrum(eigenvalues: Float32Array, rows: Float32Array): Spectrum;
  /** Top-1 Hamming matching (lowest index on ties). */
  match(queries: Descriptors, database: Descriptors): Matches;
  /** Top-k Hamming matching, 1 ≤ k ≤ 16. */
  topK(queries: Descriptors, database: Descriptors, k: number): TopK;
  /** CRC-32 (ISO-HDLC, zlib) of bytes. */
  crc32(bytes: Uint8Array | ArrayBuffer | ArrayBufferView): number;
}

/** A model loaded into the module. */
export declare class Model {
  /** Descriptor width r in bits. */
  readonly bits: number;
  /** Eigenpairs s the model consumes. */
  readonly eigenpairs: number;
  /** Spline bases m. */
  readonly bases: number;
  /** Layer widths [m, …, r]. */
  readonly widths: number[];
  /** e.g. "32 bits, 100 eigenpairs, 50-300-200-32". */
  readonly summary: string;
  /** Encodes every vertex: bit i is 1 exactly when output unit i's pre-activation is > 0. */
  encode(spectrum: Spectrum): Descriptors;
  release(): void;
}

/** A spectrum loaded into the module. */
export declare class Spectrum {
  readonly vertices: number;
  readonly eigenpairs: number;
  readonly handle: number;
  release(): void;
}
