// Type declarations of geometry.mjs, the JS API of the geometry WASM module (geometry.wasm):
// mesh parsing, unit-area cotangent operators and eigenpairs, as `lbssd spectrum` computes them.

import type { WasmSource } from './lbssd.js';

/** An error of the geometry module; the message is the lbssd command line's. */
export declare class GeometryError extends Error {
  constructor(message: string);
}

/** Stages of a progress report: the eigensolver's, and ZoomOut's. */
export declare const Stage: Readonly<{ 0: 'factor'; 1: 'lanczos'; 2: 'refine'; 3: 'zoomout' }>;

/** One progress report of the eigensolver (or of ZoomOut: done / total steps, converged = basis size). */
export interface Progress {
  stage: 'factor' | 'lanczos' | 'refine' | 'zoomout' | string;
  /** Lanczos: basis vectors built since the start or the last restart. */
  done: number;
  /** Lanczos: the basis size at which the run restarts. */
  total: number;
  /** Wanted eigenpairs converged at the last convergence test. */
  converged: number;
  /** Eigenpairs wanted. */
  wanted: number;
  restarts: number;
}

/** The eigenpairs of one mesh. */
export interface SpectrumResult {
  /** k eigenvalues of the unit-area shape, ascending (float64). */
  eigenvalues: Float64Array;
  /** n·k M-orthonormal eigenvector entries, row-major (vertex v at v·k), rounded to float32. */
  rows: Float32Array;
  vertices: number;
  eigenpairs: number;
  maxResidual: number;
  orthogonalityError: number;
  restarts: number;
  basis: number;
  power: number;
  operatorColumns: number;
  /** s with x_unit = s·x. */
  areaScale: number;
  shift: number;
}

/** A dense map A → B from correspond(), as `lbssd correspond` computes it. */
export interface MapResult {
  /** One 0-based vertex of B per vertex of A (lbssd correspond's map.txt). */
  map: Uint32Array;
  /** The initial map (codes and the orientation cue), before ZoomOut. */
  initial: Uint32Array;
  /** Shares of A's area whose mapped triangles keep / turn over / collapse their orientation. */
  preserved: number;
  reversed: number;
  degenerate: number;
  /** reversed > preserved: a left/right mirror map. */
  mirrored: boolean;
}

/** Codes as correspond() takes them (lbssd.mjs Descriptors fit). */
export interface CodesLike {
  bits: number;
  /** bits/8 bytes per vertex, the core's serialised order. */
  bytes: Uint8Array;
}

/** Instantiates the module (default: ./geometry.wasm next to geometry.mjs). */
export declare function loadGeometry(source?: WasmSource): Promise<Geometry>;

/** The loaded geometry module. Its calls are synchronous: use it from a Web Worker. */
export declare class Geometry {
  /** Largest vertex count parseMesh accepts. */
  readonly maxVertices: number;
  liveCount(): number;
  /** Parses an OFF/OBJ/PLY file (format from the name's extension, else the first bytes). @throws GeometryError */
  parseMesh(bytes: Uint8Array, name: string): MeshShape;
  /** Operators and the k smallest eigenpairs (lbssd spectrum -k K, one thread). @throws GeometryError */
  spectrum(shape: MeshShape, k: number, onProgress?: (p: Progress) => void): SpectrumResult;
  /** Eigenpairs each spectrum needs for correspond() with a model of s eigenpairs: max(120, s). */
  refineEigenpairs(modelEigenpairs: number): number;
  /**
   * The map A → B of `lbssd correspond` (codes → initial map with the orientation cue → ZoomOut →
   * mirror check). @throws GeometryError (inconsistently oriented faces: the CLI's message)
   */
  correspond(a: MeshShape, b: MeshShape, codesA: CodesLike, codesB: CodesLike, options?: { cue?: boolean; onProgress?: (p: Progress) => void }): MapResult;
}

/** A parsed mesh (held by the module until release()). */
export declare class MeshShape {
  readonly name: string;
  readonly vertices: number;
  readonly faceCount: number;
  /** n·3 positions in the file's units, file order. */
  readonly positions: Float32Array;
  /** 3 vertex indices per triangle. */
  readonly faces: Uint32Array;
  /** The reader's warnings. */
  readonly warnings: string[];
  /** CRC-64/XZ mesh checksum, as stored in .spec files. */
  readonly checksum: bigint;
  readonly handle: number;
  release(): void;
}
