// Benchmark of the browser's correspondence refinement: the geometry module's correspond() (both
// shapes' mass and orientation, the codes' initial map with the orientation cue, ZoomOut 20 → 120
// step 5, the mirror check) in Node and in headless Chromium, next to the same library function
// natively (trainer/examples/web_correspond_bench.rs, 1 and 2 threads), on the same pair in the
// same run.
//   node bench-correspond.mjs DIR NATIVE_BENCH MODEL [RUNS]   (web/bench-correspond.sh prepares them)
// DIR holds the pair (A, B) and the native .spec files. Each side runs RUNS times (default 5),
// alternating (native 1 thread, native 2 threads, Node, Chromium); medians are reported. Spectra (k = max(120, s)) and codes are computed untimed by
// each side itself (WASM: geometry.wasm + lbssd.wasm, as the page does); every WASM map is
// compared with the native one (vertices that differ are counted and printed).
import { readFileSync, mkdtempSync, rmSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { benchEnvironment, median, openBenchPage } from './bench-page.mjs';
import { loadGeometry } from './geometry.mjs';
import { load } from './lbssd.mjs';

const [dir, nativeBench, modelPath, runsArg] = process.argv.slice(2);
if (!dir || !nativeBench || !modelPath) {
  console.error('usage: node bench-correspond.mjs DIR NATIVE_BENCH MODEL [RUNS]');
  process.exit(2);
}
const runs = Number(runsArg ?? 5);
const webRoot = path.dirname(fileURLToPath(import.meta.url));
const pairs = (process.env.PAIRS ?? 'worm_a.obj:worm_b.ply').split(',').map((p) => p.split(':'));
const modelBytes = new Uint8Array(readFileSync(modelPath));

const tmp = mkdtempSync(path.join(tmpdir(), 'lbssd-bench-correspond-'));
/** Native: `runs` timed calls of the library function on `threads` threads; the map. */
function native(a, b, threads) {
  const out = path.join(tmp, 'map.txt');
  const spec = (m) => path.join(dir, `${m.replace(/\.[^.]*$/, '')}.spec`);
  const line = execFileSync(nativeBench, [modelPath, path.join(dir, a), path.join(dir, b), spec(a), spec(b), '1', String(threads), out], { encoding: 'utf8' });
  return { seconds: JSON.parse(line.trim().split('\n').pop()).seconds[0], map: readFileSync(out, 'utf8').trimEnd().split('\n').map(Number) };
}

// The WASM side, the same code in Node and in the page: prepare(a, b) computes both spectra and
// codes (untimed), then time() runs correspond() once.
const prepareSource = `
  async function prepare(geo, lb, modelBytes, files) {
    const model = lb.loadModel(modelBytes);
    const s = model.eigenpairs;
    const k = geo.refineEigenpairs(s);
    const meshes = files.map(([name, bytes]) => geo.parseMesh(bytes, name));
    const codes = meshes.map((m) => {
      const sp = geo.spectrum(m, k);
      const n = m.vertices;
      const rows = new Float32Array(n * s);
      for (let v = 0; v < n; v++) rows.set(sp.rows.subarray(v * k, v * k + s), v * s);
      const spec = lb.loadSpectrum(Float32Array.from(sp.eigenvalues.subarray(0, s)), rows);
      const c = model.encode(spec);
      spec.release();
      return c;
    });
    model.release();
    return { meshes, codes };
  }
`;
// eslint-disable-next-line no-new-func
const prepare = new Function(`${prepareSource}; return prepare;`)();

const [geo, lb] = await Promise.all([loadGeometry(), load()]);
/** Node: spectra and codes once (untimed), then `once()` times one correspond() call. */
async function nodeSide(a, b) {
  const files = [a, b].map((f) => [f, new Uint8Array(readFileSync(path.join(dir, f)))]);
  const { meshes, codes } = await prepare(geo, lb, modelBytes, files);
  return {
    once() {
      const t = process.hrtime.bigint();
      const map = geo.correspond(meshes[0], meshes[1], codes[0], codes[1]).map;
      return { seconds: Number(process.hrtime.bigint() - t) / 1e9, map: Array.from(map) };
    },
    release: () => meshes.forEach((m) => m.release()),
  };
}

// Chromium: serve web/ and DIR, load both modules in the page, time correspond() there.
const { origin, page, chromiumVersion, close } = await openBenchPage({ title: 'lbssd refinement benchmark', webRoot, meshDir: dir });
await page.evaluate(
  async ([o, src]) => {
    const { loadGeometry } = await import(`${o}/geometry.mjs`);
    const { load } = await import(`${o}/lbssd.mjs`);
    window.geo = await loadGeometry(`${o}/geometry.wasm`);
    window.lb = await load(`${o}/lbssd.wasm`);
    // eslint-disable-next-line no-new-func
    window.prepare = new Function(`${src}; return prepare;`)();
  },
  [origin, prepareSource],
);
/** Chromium: the same, in the page (window.state holds the prepared pair). */
async function browserPrepare(a, b) {
  await page.evaluate(
    async ([o, a, b, model]) => {
      const files = await Promise.all([a, b].map(async (f) => [f, new Uint8Array(await (await fetch(`${o}/meshes/${f}`)).arrayBuffer())]));
      window.state = await window.prepare(window.geo, window.lb, new Uint8Array(model), files);
    },
    [origin, a, b, Array.from(modelBytes)],
  );
}
async function browserOnce() {
  return page.evaluate(() => {
    const { meshes, codes } = window.state;
    const t = performance.now();
    const map = window.geo.correspond(meshes[0], meshes[1], codes[0], codes[1]).map;
    return { seconds: (performance.now() - t) / 1000, map: Array.from(map) };
  });
}

const differ = (x, y) => x.filter((j, q) => y[q] !== j).length;
const rows = [];
const load0 = loadavg()[0];
for (const [a, b] of pairs) {
  const t = { native1: [], native2: [], node: [], chromium: [] };
  const nd = await nodeSide(a, b);
  await browserPrepare(a, b);
  const differs = { node: 0, chromium: 0 };
  let nat = null;
  for (let r = 0; r < runs; r++) {
    nat = native(a, b, 1);
    t.native1.push(nat.seconds);
    t.native2.push(native(a, b, 2).seconds);
    const x = nd.once();
    t.node.push(x.seconds);
    differs.node = Math.max(differs.node, differ(x.map, nat.map));
    const y = await browserOnce();
    t.chromium.push(y.seconds);
    differs.chromium = Math.max(differs.chromium, differ(y.map, nat.map));
  }
  nd.release();
  const row = { pair: `${a} → ${b}`, vertices: nat.map.length, native1: median(t.native1), native2: median(t.native2), node: median(t.node), chromium: median(t.chromium), mapDiffers: differs, runs: t };
  rows.push(row);
  console.log(
    `${row.pair}  n=${row.vertices}  native ${row.native1.toFixed(3)} s (1 thread), ${row.native2.toFixed(3)} s (2 threads)  node ${row.node.toFixed(3)} s (${(row.node / row.native1).toFixed(2)}× 1-thread native)  chromium ${row.chromium.toFixed(3)} s (${(row.chromium / row.native1).toFixed(2)}×)  vertices differing from native: node ${differs.node}, chromium ${differs.chromium}`,
  );
}
console.log(
  JSON.stringify({
    ...benchEnvironment({ webRoot, chromiumVersion, load0 }),
    runs,
    rows,
  }),
);
await close();
rmSync(tmp, { recursive: true, force: true });
