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
// final step), 'encode', 'match', 'correspondence-refinement'.
import { loadGeometry } from './geometry.mjs';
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

/**
 * The correspondence refinement step — the plug-in point for the correspondence issue's ZoomOut
 * (lbssd-geometry's refinement, not on this branch yet). It receives both spectra and the raw
 * Hamming matches (`ab`: A → B, `ba`: B → A, each `{ index, distance }`) and returns null when no
 * refinement is available (then the page shows and saves the raw matches, as `lbssd match`
 * does), or `{ method, ab, ba }` in the same shapes as the raw matches (`distance`: the Hamming
 * distance of the refined pair's codes, so the saved file keeps `lbssd match`'s format). The page
 * already uses them when present: it colours B by the refined `ba`, saves the refined `ab` and
 * names `method`. When the geometry module gains a refinement export, call it here through `geo`
 * (it runs in this worker, with its own progress stage 'correspondence-refinement').
 */
function refineCorrespondence(/* geo, spectra, raw */) {
  return null;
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
    const k = model.eigenpairs;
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
    const codes = spectra.map((s, i) => {
      // The core encodes f32 eigenvalues and rows (what a .spec or pack holds, rounded).
      const sp = lb.loadSpectrum(Float32Array.from(s.eigenvalues), s.rows);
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
    // ── Correspondence refinement (ZoomOut) plugs in here ─────────────────────────────────
    progress(null, 'correspondence-refinement');
    const refined = refineCorrespondence(geo, spectra, { ab, ba });
    // ───────────────────────────────────────────────────────────────────────────────────────
    timings.total = performance.now() - t0;
    const shapes = meshes.map((m, i) => ({
      name: m.name,
      vertices: m.vertices,
      positions: m.positions,
      faces: m.faces,
      warnings: m.warnings,
      checksum: m.checksum.toString(16).padStart(16, '0'),
      eigenvalues: spectra[i].eigenvalues,
      maxResidual: spectra[i].maxResidual,
      orthogonalityError: spectra[i].orthogonalityError,
      codes: codes[i].bytes,
      bits: codes[i].bits,
    }));
    const transfer = [ab.index.buffer, ab.distance.buffer, ba.index.buffer, ba.distance.buffer];
    if (refined) for (const x of [refined.ab, refined.ba]) transfer.push(x.index.buffer, x.distance.buffer);
    for (const s of shapes) transfer.push(s.positions.buffer, s.faces.buffer, s.codes.buffer);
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
