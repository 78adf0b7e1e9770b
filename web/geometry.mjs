// geometry.mjs — the JavaScript API of lbssd's geometry module (trainer/geometry/wasm, built
// into web/geometry.wasm): parse a mesh file, build its unit-area cotangent operators and compute
// its smallest eigenpairs, exactly as `lbssd spectrum` does on one thread.
//
//   import { loadGeometry } from './geometry.mjs';
//   const geo = await loadGeometry();                       // ./geometry.wasm next to this file
//   const mesh = geo.parseMesh(bytes, 'pose.obj');          // throws GeometryError with the CLI's text
//   const spec = geo.spectrum(mesh, 100, (p) => console.log(p.stage, p.done, p.total));
//   // spec.eigenvalues: Float64Array k; spec.rows: Float32Array n·k, row-major (vertex-major)
//   const map = geo.correspond(meshA, meshB, codesA, codesB);   // lbssd correspond's refined map
//   mesh.release();
//
// It runs synchronously (seconds to minutes for large meshes): call it from a Web Worker
// (web/worker.mjs does) so the page stays responsive. Conventions: lbssd-geometry's (positive
// semi-definite cotangent L, lumped barycentric mass, unit-area shape, ascending eigenvalues,
// M-orthonormal eigenvectors whose largest-magnitude entry is positive).

import { readWasmSource, instantiate } from './wasm-source.mjs';

/** An error reported by the geometry module; `message` is the lbssd command line's text. */
export class GeometryError extends Error {
  constructor(message) {
    super(message);
    this.name = 'GeometryError';
  }
}

/** Stages of a progress report (lbssd_geometry::progress::Stage): the eigensolver's, and ZoomOut's. */
export const Stage = Object.freeze({ 0: 'factor', 1: 'lanczos', 2: 'refine', 3: 'zoomout' });

/**
 * Instantiates the geometry module. `source`: a URL or path (relative to this file), the module
 * bytes, or a compiled WebAssembly.Module; default ./geometry.wasm.
 * @returns {Promise<Geometry>}
 */
export async function loadGeometry(source) {
  const bytes = await readWasmSource(source, 'geometry.wasm');
  const geo = new Geometry();
  geo._attach(await instantiate(bytes, { lbssd: { progress: (...a) => geo._progress(...a) } }));
  return geo;
}

/** The loaded geometry module. Create with `loadGeometry()`. */
export class Geometry {
  #x;
  #onProgress = null;
  #decoder = new TextDecoder();

  /** @internal */
  _attach(instance) {
    this.#x = instance.exports;
    for (const name of ['memory', 'geo_alloc', 'geo_mesh_parse', 'geo_spectrum']) {
      if (!(name in this.#x)) throw new Error(`lbssd: the geometry module has no export ${name}`);
    }
    /** Largest vertex count parseMesh accepts (the module's MAX_VERTICES). */
    this.maxVertices = this.#x.geo_max_vertices();
  }

  /** @internal called by the module during spectrum() */
  _progress(stage, done, total, converged, wanted, restarts) {
    this.#onProgress?.({ stage: Stage[stage] ?? String(stage), done, total, converged, wanted, restarts });
  }

  /** Live buffers and shapes inside the module (0 when nothing is held). */
  liveCount() {
    return this.#x.geo_live_count();
  }

  #error() {
    const x = this.#x;
    const ptr = x.geo_error_ptr() >>> 0;
    const len = x.geo_error_len() >>> 0;
    return new GeometryError(this.#decoder.decode(new Uint8Array(x.memory.buffer, ptr, len).slice()));
  }

  #copyIn(bytes) {
    const ptr = this.#x.geo_alloc(bytes.length) >>> 0;
    if (ptr === 0) throw this.#error();
    new Uint8Array(this.#x.memory.buffer, ptr, bytes.length).set(bytes);
    return ptr;
  }

  /** A copy of `count` elements of `Type` at module address `ptr`. */
  #view(Type, ptr, count) {
    return new Type(this.#x.memory.buffer, ptr >>> 0, count).slice();
  }

  /**
   * Parses a mesh file (OFF, OBJ or PLY; the format from the name's extension, else from the
   * first bytes), as `lbssd` reads it.
   * @param {Uint8Array} bytes the file's contents
   * @param {string} name the file's name (used for the format and in error messages)
   * @returns {MeshShape}
   * @throws {GeometryError} with the CLI's message (file, line, problem), or the page's size limits
   */
  parseMesh(bytes, name) {
    if (!(bytes instanceof Uint8Array)) throw new TypeError('parseMesh expects a Uint8Array');
    const nameBytes = new TextEncoder().encode(String(name));
    const x = this.#x;
    const pd = this.#copyIn(bytes);
    let pn = 0;
    try {
      pn = this.#copyIn(nameBytes);
      const h = x.geo_mesh_parse(pd, bytes.length, pn, nameBytes.length);
      if (h < 0) throw this.#error();
      return new MeshShape(this, h, String(name));
    } finally {
      x.geo_free(pd);
      if (pn) x.geo_free(pn);
    }
  }

  /** @internal */
  _meshData(h) {
    const x = this.#x;
    const n = x.geo_mesh_count(h, 0);
    const f = x.geo_mesh_count(h, 1);
    if (n < 0 || f < 0) throw this.#error();
    const positions = this.#view(Float32Array, x.geo_mesh_positions(h), 3 * n);
    const faces = this.#view(Uint32Array, x.geo_mesh_faces(h), 3 * f);
    const wl = x.geo_mesh_warnings_len(h);
    const warnings = wl > 0 ? this.#decoder.decode(this.#view(Uint8Array, x.geo_mesh_warnings_ptr(h), wl)).split('\n') : [];
    const lo = BigInt(x.geo_mesh_checksum(h, 0) >>> 0);
    const hi = BigInt(x.geo_mesh_checksum(h, 1) >>> 0);
    return { vertices: n, faceCount: f, positions, faces, warnings, checksum: (hi << 32n) | lo };
  }

  /**
   * Builds the shape's operators and computes its `k` smallest eigenpairs (lbssd spectrum -k K).
   * @param {MeshShape} shape
   * @param {number} k eigenpairs, 1 ≤ k < vertices
   * @param {(p: {stage: string, done: number, total: number, converged: number, wanted: number, restarts: number}) => void} [onProgress]
   * @returns {{eigenvalues: Float64Array, rows: Float32Array, vertices: number, eigenpairs: number,
   *   maxResidual: number, orthogonalityError: number, restarts: number, basis: number, power: number,
   *   operatorColumns: number, areaScale: number, shift: number}}
   * @throws {GeometryError} when the operators or the eigensolver fail (the CLI's message)
   */
  spectrum(shape, k, onProgress) {
    if (!(shape instanceof MeshShape)) throw new TypeError('spectrum expects a MeshShape from parseMesh');
    if (!(Number.isInteger(k) && k >= 1)) throw new RangeError(`k must be a positive integer, got ${k}`);
    const x = this.#x;
    const h = shape.handle;
    this.#onProgress = onProgress ?? null;
    try {
      if (x.geo_spectrum(h, k) < 0) throw this.#error();
    } finally {
      this.#onProgress = null;
    }
    const stat = (i) => x.geo_spectrum_stat(h, i);
    return {
      eigenvalues: this.#view(Float64Array, x.geo_spectrum_values(h), k),
      rows: this.#view(Float32Array, x.geo_spectrum_rows(h), shape.vertices * k),
      vertices: shape.vertices,
      eigenpairs: k,
      maxResidual: stat(0),
      orthogonalityError: stat(1),
      restarts: stat(2),
      basis: stat(3),
      power: stat(4),
      operatorColumns: stat(5),
      areaScale: stat(6),
      shift: stat(7),
    };
  }

  /**
   * The eigenpairs each shape's spectrum needs for correspond() with a model of
   * `modelEigenpairs` (lbssd correspond's: max(120, modelEigenpairs)).
   * @param {number} modelEigenpairs
   * @returns {number}
   */
  refineEigenpairs(modelEigenpairs) {
    if (!(Number.isInteger(modelEigenpairs) && modelEigenpairs >= 1)) throw new RangeError(`modelEigenpairs must be a positive integer, got ${modelEigenpairs}`);
    return this.#x.geo_refine_eigenpairs(modelEigenpairs);
  }

  /**
   * The dense map A → B, exactly as `lbssd correspond A B --model M --samples 2000` computes it
   * (lbssd_geometry::refine::mapping::correspond with its defaults: initial map from the codes
   * with the orientation cue, ZoomOut 20 → 120 step 5, orthogonal projection, then the mirror
   * check; the iterations run on 2,000 farthest points of A, where the command line's default
   * runs on every vertex, since the page has one thread and accepts 60,000 vertices). Both shapes need a spectrum() of at least refineEigenpairs(s) pairs.
   * @param {MeshShape} a query shape A
   * @param {MeshShape} b target shape B
   * @param {{bits: number, bytes: Uint8Array}} codesA A's codes (lbssd.mjs Descriptors: bits/8 bytes per vertex)
   * @param {{bits: number, bytes: Uint8Array}} codesB B's codes, same width
   * @param {{cue?: boolean, onProgress?: (p: object) => void}} [options] cue: the orientation
   *   cue (default true, the CLI's default; false is `--no-orientation`); onProgress: ZoomOut's
   *   steps ({ stage: 'zoomout', done, total, converged: basis size, wanted: 120 })
   * @returns {{map: Uint32Array, initial: Uint32Array, preserved: number, reversed: number, degenerate: number, mirrored: boolean}}
   *   map: one vertex of B per vertex of A (lbssd correspond's map.txt); initial: the map of the
   *   codes (and the cue) before ZoomOut; preserved / reversed / degenerate: shares of A's area
   *   whose mapped triangles keep / turn over / collapse; mirrored: reversed > preserved
   * @throws {GeometryError} the CLI's message (e.g. inconsistently oriented faces, naming the file)
   */
  correspond(a, b, codesA, codesB, options = {}) {
    for (const s of [a, b]) if (!(s instanceof MeshShape)) throw new TypeError('correspond expects MeshShapes from parseMesh');
    for (const c of [codesA, codesB]) if (!(c?.bytes instanceof Uint8Array) || !Number.isInteger(c.bits)) throw new TypeError('correspond expects codes { bits, bytes: Uint8Array }');
    if (codesA.bits !== codesB.bits) throw new RangeError(`codes of ${codesA.bits} and ${codesB.bits} bits`);
    const x = this.#x;
    const pa = this.#copyIn(codesA.bytes);
    let pb = 0;
    let h = -1;
    this.#onProgress = options.onProgress ?? null;
    try {
      pb = this.#copyIn(codesB.bytes);
      h = x.geo_correspond(a.handle, b.handle, pa, codesA.bytes.length, pb, codesB.bytes.length, codesA.bits, options.cue === false ? 0 : 1);
      if (h < 0) throw this.#error();
      const n = x.geo_map_len(h);
      const out = {
        map: this.#view(Uint32Array, x.geo_map_entries(h, 0), n),
        initial: this.#view(Uint32Array, x.geo_map_entries(h, 1), n),
        preserved: x.geo_map_stat(h, 0),
        reversed: x.geo_map_stat(h, 1),
        degenerate: x.geo_map_stat(h, 2),
        mirrored: x.geo_map_stat(h, 3) === 1,
      };
      return out;
    } finally {
      this.#onProgress = null;
      if (h > 0) x.geo_release(h);
      x.geo_free(pa);
      if (pb) x.geo_free(pb);
    }
  }

  /** @internal */
  _release(h) {
    if (this.#x.geo_release(h) < 0) throw this.#error();
  }
}

/** A mesh parsed by the geometry module (its copy stays in the module until release()). */
export class MeshShape {
  #geo;
  #handle;
  constructor(geo, handle, name) {
    this.#geo = geo;
    this.#handle = handle;
    const d = geo._meshData(handle);
    /** The file name it was parsed under. */
    this.name = name;
    /** Vertex count n. */
    this.vertices = d.vertices;
    /** Triangle count. */
    this.faceCount = d.faceCount;
    /** Float32Array n·3: positions in the file's units, file order (a copy). */
    this.positions = d.positions;
    /** Uint32Array 3 per triangle (a copy). */
    this.faces = d.faces;
    /** The reader's warnings (what `lbssd spectrum` prints as warning lines). */
    this.warnings = d.warnings;
    /** CRC-64/XZ mesh checksum (lbssd_geometry::spectrum::mesh_checksum, stored in .spec files). */
    this.checksum = d.checksum;
  }

  /** The module's handle. */
  get handle() {
    if (this.#handle === 0) throw new Error('lbssd: this mesh was released');
    return this.#handle;
  }

  /** Frees the module's copy. */
  release() {
    this.#geo._release(this.handle);
    this.#handle = 0;
  }
}
