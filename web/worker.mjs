// worker.mjs — the page's Web Worker: a person's two meshes from file bytes to a correspondence,
// off the main thread. Both WASM modules run here: geometry.wasm (parse, operators, eigenpairs)
// and lbssd.wasm (encode, match). Nothing leaves the page: the files arrive by postMessage and
// the results go back the same way.
//
// Protocol (main → worker): { type: 'run', files: [{ name, bytes: ArrayBuffer }, { name, bytes }],
//   model: ArrayBuffer (.lbssd) }.
// Worker → main, in order:
//   { type: 'ready', maxVertices }                        once, after both modules loaded
//   { type: 'progress', file: 0|1|null, stage, done, total, converged, wanted, restarts }
//   { type: 'error', file: 0|1|null, message }            the CLI's message; the run stops
//   { type: 'result', shapes: [...], ab, ba, refined, timings }
// Stages: 'parse', 'operators+factor' ('factor'), 'lanczos', 'refine' (the eigensolver's own
// final step), 'encode', 'match', 'correspondence-refinement' (done / total: ZoomOut's steps).
// Each spectrum has the eigenpairs `lbssd correspond` computes (max(120, the model's s):
// geometry's refineEigenpairs); the codes use its first s, as the CLI's do.
import { loadGeometry, GeometryError } from './geometry.mjs';
import { load } from './lbssd.mjs';

const ready = Promise.all([loadGeometry(), load()]).then(([geo, lb]) => {
  postMessage({ type: 'ready', maxVertices: geo.maxVertices });
  return { geo, lb };
});
ready.catch((e) => postMessage({ type: 'error', file: null, message: `cannot load the WASM modules: ${e.message}` }));

/** A failure of one file's step, reported with the file's index. */
class FileError extends Error {
  constructor(file, error) {
    super(typeof error === 'string' ? error : error.message, { cause: error });
    this.file = file;
  }
}

/** A trap of a WASM module (panic = abort, out of memory): its state is lost, restart it. */
const isTrap = (e) => e instanceof WebAssembly.RuntimeError || e?.cause instanceof WebAssembly.RuntimeError;

export const REFINEMENT_METHOD = 'ZoomOut + orientation cue';

/**
 * The correspondence refinement: `lbssd correspond`'s refined map A → B from both meshes, their
 * spectra (held by the geometry module) and their codes, through geometry.wasm's correspond()
 * (lbssd_geometry::refine::mapping::correspond, the function the CLI calls, with its defaults).
 * Returns `{ method, map, initial, preserved, reversed, degenerate, mirrored }` (map: Uint32Array,
 * one vertex of B per vertex of A), or `{ method: null, error }` when the geometry module refuses
 * (a mesh whose faces are not consistently oriented: the CLI's message, which refuses too); the
 * page then shows and saves the raw matches only. A trap (out of memory) is thrown on.
 */
function refineCorrespondence(geo, meshes, codes) {
  try {
    const r = geo.correspond(meshes[0], meshes[1], codes[0], codes[1], {
      onProgress: (p) => progress(null, 'correspondence-refinement', { done: p.done, total: p.total, converged: p.converged, wanted: p.wanted }),
    });
    return { method: REFINEMENT_METHOD, ...r };
  } catch (e) {
    if (isTrap(e) || !(e instanceof GeometryError)) throw e;
    return { method: null, error: e.message };
  }
}

/** Columns 0..s−1 of a row-major n × k Float32Array, as a row-major n × s one. */
function firstColumns(rows, k, s) {
  if (k === s) return rows;
  const n = rows.length / k;
  const out = new Float32Array(n * s);
  for (let v = 0; v < n; v++) out.set(rows.subarray(v * k, v * k + s), v * s);
  return out;
}

function progress(file, stage, p = {}) {
  postMessage({ type: 'progress', file, stage, done: 0, total: 1, converged: 0, wanted: 0, restarts: 0, ...p });
}

async function run({ files, model: modelBytes }) {
  const { geo, lb } = await ready;
  const t0 = performance.now();
  const meshes = [];
  const spectra = [];
  const held = [];
  const timings = {};
  try {
    const model = lb.loadModel(new Uint8Array(modelBytes));
    held.push(model);
    const s = model.eigenpairs;
    const k = geo.refineEigenpairs(s);
    // Both files are parsed first, so that a bad second file is reported before minutes of work
    // on the first.
    files.forEach((f, i) => {
      progress(i, 'parse');
      try {
        meshes.push(geo.parseMesh(new Uint8Array(f.bytes), f.name));
      } catch (e) {
        throw new FileError(i, e);
      }
      held.push(meshes[i]);
    });
    timings.parse = performance.now() - t0;
    meshes.forEach((m, i) => {
      const t = performance.now();
      progress(i, 'operators');
      try {
        spectra.push(geo.spectrum(m, k, (p) => progress(i, p.stage, p)));
      } catch (e) {
        throw new FileError(i, e);
      }
      timings[`eigen${i}`] = performance.now() - t;
    });
    const t1 = performance.now();
    progress(null, 'encode');
    const codes = spectra.map((sp0, i) => {
      // The core encodes f32 eigenvalues and rows (what a .spec or pack holds, rounded): the
      // first s of the k computed, as `lbssd correspond` encodes the first s of its k.
      const sp = lb.loadSpectrum(Float32Array.from(sp0.eigenvalues.subarray(0, s)), firstColumns(sp0.rows, k, s));
      try {
        return model.encode(sp);
      } catch (e) {
        throw new FileError(i, isTrap(e) ? e : `${files[i].name}: ${e.message}`);
      } finally {
        sp.release();
      }
    });
    timings.encode = performance.now() - t1;
    const t2 = performance.now();
    progress(null, 'match');
    const ab = lb.match(codes[0], codes[1]);
    const ba = lb.match(codes[1], codes[0]);
    timings.match = performance.now() - t2;
    const t3 = performance.now();
    progress(null, 'correspondence-refinement');
    const refined = refineCorrespondence(geo, meshes, codes);
    timings.refinement = performance.now() - t3;
    timings.total = performance.now() - t0;
    const shapes = meshes.map((m, i) => ({
      name: m.name,
      vertices: m.vertices,
      positions: m.positions,
      faces: m.faces,
      warnings: m.warnings,
      checksum: m.checksum.toString(16).padStart(16, '0'),
      eigenvalues: spectra[i].eigenvalues,
      eigenpairs: k,
      maxResidual: spectra[i].maxResidual,
      orthogonalityError: spectra[i].orthogonalityError,
      codes: codes[i].bytes,
      bits: codes[i].bits,
    }));
    const transfer = [ab.index.buffer, ab.distance.buffer, ba.index.buffer, ba.distance.buffer];
    if (refined.map) transfer.push(refined.map.buffer, refined.initial.buffer);
    for (const sh of shapes) transfer.push(sh.positions.buffer, sh.faces.buffer, sh.codes.buffer);
    postMessage({ type: 'result', shapes, ab, ba, refined, timings, model: model.summary }, transfer);
  } catch (e) {
    const file = e instanceof FileError ? e.file : null;
    if (isTrap(e)) {
      const which = file === null ? '' : `${files[file].name}: `;
      postMessage({ type: 'error', file, fatal: true, message: `${which}the WASM module stopped (${e.message}; out of memory?). It has been restarted; try a smaller mesh.` });
    } else {
      postMessage({ type: 'error', file, message: e.message ?? String(e) });
    }
  } finally {
    for (const h of held) {
      try {
        h.release();
      } catch {
        // already released; nothing to free
      }
    }
  }
}

onmessage = (event) => {
  if (event.data?.type === 'run') run(event.data);
};
