// Type declarations of pack.mjs, the reader of the demo pack (.lbssdweb).

/** The pack format version this reader understands. */
export declare const PACK_VERSION: 1;

/** CRC-32 (ISO-HDLC, zlib) of bytes. */
export declare function crc32(bytes: Uint8Array): number;

/** One shape of a pack (arrays are views into the pack's buffer). */
export interface PackShape {
  name: string;
  positions: Float32Array;
  faces: Uint32Array;
  eigenvalues: Float32Array;
  rows: Float32Array;
  vertices: number;
  eigenpairs: number;
}

/** The META section written by `lbssd export-web`. */
export interface PackMeta {
  title: string;
  model: string;
  shapes: string;
  groundTruth?: string;
  protocol?: string;
  redistributable?: boolean;
  bits?: number;
  eigenpairs?: number;
  /** The model's mean accuracy over its protocol's test pairs (hit rates 0–1, Fig5 of 100). */
  expected?: { pairs: number; hit1: number; hit5: number; fig5: number };
  [key: string]: unknown;
}

/** A parsed pack. */
export interface Pack {
  meta: PackMeta;
  /** A .lbssd model file. */
  model: Uint8Array;
  shapes: PackShape[];
  /** For each vertex of shape 0 its vertex of shape 1, or null. */
  groundTruth: Uint32Array | null;
}

/** Parses and checks a pack. @throws Error on a bad magic, version, table, CRC or missing section. */
export declare function readPack(buffer: ArrayBuffer): Pack;
