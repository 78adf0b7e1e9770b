// The geometry module (geometry.wasm) in Node, against the native CLI on the same files
// (web/out/upload, written by web/run-tests.sh): the same mesh checksum, eigenvalues equal to
// 1e-10 relative, the CLI's error messages, the size limit, progress reports, no leaks; the
// refined map of `lbssd correspond` and its refusal of inconsistently oriented faces.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { loadGeometry, GeometryError } from '../geometry.mjs';
import { load } from '../lbssd.mjs';
import { readSpec } from './native-files.mjs';

const webRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const upload = path.join(webRoot, 'out', 'upload');
const file = (n) => new Uint8Array(readFileSync(path.join(upload, n)));
const expected = JSON.parse(readFileSync(path.join(webRoot, 'demo', 'expected.json'), 'utf8'));
const geo = await loadGeometry();

test('eigenpairs equal lbssd spectrum on the same files', () => {
  for (const [name, spec] of [['worm_a.obj', 'worm_a.spec'], ['worm_b.ply', 'worm_b.spec']]) {
    const native = readSpec(readFileSync(path.join(upload, spec)));
    const mesh = geo.parseMesh(file(name), name);
    assert.equal(mesh.vertices, native.n);
    assert.equal(mesh.checksum, native.checksum, `${name}: the same mesh`);
    const reports = [];
    const s = geo.spectrum(mesh, native.k, (p) => reports.push(p));
    assert.equal(s.eigenvalues.length, native.k);
    assert.equal(s.rows.length, native.n * native.k);
    let worst = 0;
    for (let j = 0; j < native.k; j++) {
      worst = Math.max(worst, Math.abs(s.eigenvalues[j] - native.values[j]) / Math.max(Math.abs(native.values[j]), 1));
    }
    assert.ok(worst <= 1e-10, `${name}: eigenvalues differ by ${worst.toExponential(2)} relative`);
    assert.ok(s.maxResidual <= 1e-8 && s.orthogonalityError <= 1e-8);
    assert.ok(Math.abs(s.areaScale - native.areaScale) <= 1e-12 * native.areaScale);
    // The first eigenvector is the constant ±1 of a unit-area mesh, signed positive.
    assert.ok(Math.abs(s.rows[0] - 1) < 1e-6 && Math.abs(s.rows[(native.n - 1) * native.k] - 1) < 1e-6);
    // Progress: factor first, then Lanczos reports with growing bases, then the refinement.
    assert.equal(reports[0].stage, 'factor');
    const lanczos = reports.filter((p) => p.stage === 'lanczos');
    assert.ok(lanczos.length >= 4 && lanczos.every((p) => p.wanted === native.k && p.done < p.total));
    assert.equal(reports.at(-1).stage, 'refine');
    mesh.release();
  }
  assert.equal(geo.liveCount(), 0);
});

test('bad files get the lbssd command line messages', () => {
  const cli = readFileSync(path.join(upload, 'broken.stderr'), 'utf8').trim().replace(/^lbssd: error: /, '');
  assert.throws(() => geo.parseMesh(file('broken.off'), 'broken.off'), (e) => e instanceof GeometryError && e.message === cli);
  const enc = new TextEncoder();
  assert.throws(() => geo.parseMesh(enc.encode('hello'), 'notes.txt'), { message: 'notes.txt: unknown mesh format (expected .off, .obj or .ply)' });
  // Sniffed from the first bytes when the extension says nothing.
  const tri = geo.parseMesh(enc.encode('OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n'), 'upload');
  assert.equal(tri.vertices, 3);
  // Too few vertices for the model's eigenpairs: the eigensolver's message, named by file.
  assert.throws(() => geo.spectrum(tri, expected.eigenpairs), {
    message: `upload: eigensolver: asked for ${expected.eigenpairs} eigenpairs of a problem of order 3; need 1 ≤ k < n`,
  });
  tri.release();
  const ply = readFileSync(path.join(upload, 'worm_b.ply'));
  assert.throws(() => geo.parseMesh(new Uint8Array(ply.subarray(0, ply.length - 40)), 'cut.ply'), (e) => e instanceof GeometryError && /^cut\.ply: /.test(e.message));
  assert.throws(() => geo.parseMesh('OFF', 'x.off'), TypeError);
  assert.equal(geo.liveCount(), 0);
});

test('meshes above the size limit are refused with a message naming it', () => {
  const max = geo.maxVertices;
  assert.equal(max, 60000);
  let big = `OFF\n${max + 1} 1 0\n`;
  for (let i = 0; i <= max; i++) big += `${i} 0 ${i % 2}\n`;
  big += '3 0 1 2\n';
  assert.throws(() => geo.parseMesh(new TextEncoder().encode(big), 'big.off'), {
    message: `big.off: ${max + 1} vertices is more than this page's limit of ${max} vertices (the lbssd command line has no limit)`,
  });
  assert.equal(geo.liveCount(), 0);
});

/** Parses `name`, computes its spectrum (k = max(120, s)) and its codes (the first s), as the page's worker does. */
function shapeWithCodes(lb, model, name) {
  const s = model.eigenpairs;
  const k = geo.refineEigenpairs(s);
  const mesh = geo.parseMesh(file(name), name);
  const sp = geo.spectrum(mesh, k);
  const rows = new Float32Array(mesh.vertices * s);
  for (let v = 0; v < mesh.vertices; v++) rows.set(sp.rows.subarray(v * k, v * k + s), v * s);
  const spec = lb.loadSpectrum(Float32Array.from(sp.eigenvalues.subarray(0, s)), rows);
  const codes = model.encode(spec);
  spec.release();
  return { mesh, codes };
}

test('correspond gives lbssd correspond\'s map and refuses inconsistent faces with its message', async () => {
  const lb = await load();
  const model = lb.loadModel(new Uint8Array(readFileSync(path.join(webRoot, 'demo', 'model.lbssd'))));
  assert.equal(geo.refineEigenpairs(model.eigenpairs), Math.max(120, model.eigenpairs));
  const [a, b, f] = ['worm_a.obj', 'worm_b.ply', 'worm_flip.obj'].map((n) => shapeWithCodes(lb, model, n));
  const reports = [];
  const r = geo.correspond(a.mesh, b.mesh, a.codes, b.codes, { onProgress: (p) => reports.push(p) });
  const native = readFileSync(path.join(upload, 'map.txt'), 'utf8').trimEnd().split('\n').map(Number);
  assert.equal(r.map.length, native.length);
  const differing = native.filter((j, q) => r.map[q] !== j).length;
  assert.equal(differing, 0, `${differing} of ${native.length} refined images differ from lbssd correspond's`);
  assert.ok(r.preserved > 0.9 && !r.mirrored, JSON.stringify(r));
  // ZoomOut's progress: 0 … 22 of 22 (21 steps of 20 → 120 by 5, then the map of every vertex).
  assert.ok(reports.every((p) => p.stage === 'zoomout' && p.wanted === 120));
  assert.deepEqual(reports.map((p) => p.done), Array.from({ length: reports.length }, (_, i) => i));
  assert.equal(reports.at(-1).done, reports.at(-1).total);
  // Inconsistently oriented faces: the CLI's message (it names the file, A checked first).
  const cli = readFileSync(path.join(upload, 'flip.stderr'), 'utf8').trim().replace(/^lbssd: error: /, '');
  assert.throws(() => geo.correspond(f.mesh, b.mesh, f.codes, b.codes), (e) => e instanceof GeometryError && e.message === cli);
  // Without the cue (--no-orientation) it runs.
  assert.equal(geo.correspond(f.mesh, b.mesh, f.codes, b.codes, { cue: false }).map.length, f.mesh.vertices);
  // Codes of another width, or of the wrong count, are refused before any work.
  assert.throws(() => geo.correspond(a.mesh, b.mesh, a.codes, { bits: 16, bytes: new Uint8Array(2 * b.mesh.vertices) }), RangeError);
  assert.throws(() => geo.correspond(a.mesh, b.mesh, a.codes, { bits: 32, bytes: new Uint8Array(8) }), (e) => e instanceof GeometryError && /^worm_b\.ply: codes: /.test(e.message));
  for (const x of [a, b, f]) x.mesh.release();
  model.release();
  assert.equal(geo.liveCount(), 0);
});
