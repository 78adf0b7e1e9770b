// Benchmark of the browser's eigensolver: operators + the k smallest eigenpairs of a 4,898- and a
// 12,542-vertex mesh (k = 100 and 300) by the geometry module in Node and in headless Chromium,
// next to native `lbssd spectrum --threads 1` on the same files, in the same run.
//   node bench-eigen.mjs DIR LBSSD_BIN [RUNS]     (web/bench-eigen.sh prepares DIR and the binary)
// Each (mesh, k) runs native, Node and Chromium in turn, RUNS times (default 3), alternating, and
// reports the medians; every WASM result must match the native eigenvalues to 1e-10 relative.
// Times: native = the CLI's own "operators" + "eigenpairs" seconds (no file parsing or
// writing); WASM = the geometry module's spectrum() call (operators and eigenpairs, same work).
// Chromium runs the module on the page's main thread of an otherwise empty page.
import { readFileSync, mkdtempSync, rmSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { benchEnvironment, median, openBenchPage } from './bench-page.mjs';
import { loadGeometry } from './geometry.mjs';
import { readSpec } from './test/native-files.mjs';

const [dir, lbssd, runsArg] = process.argv.slice(2);
if (!dir || !lbssd) {
  console.error('usage: node bench-eigen.mjs DIR LBSSD_BIN [RUNS]');
  process.exit(2);
}
const runs = Number(runsArg ?? 3);
const webRoot = path.dirname(fileURLToPath(import.meta.url));
const cases = [
  ['worm5k.off', 100],
  ['worm5k.off', 300],
  ['worm12k.off', 100],
  ['worm12k.off', 300],
];

function checkAgainst(native, values, what) {
  let worst = 0;
  for (let j = 0; j < native.k; j++) worst = Math.max(worst, Math.abs(values[j] - native.values[j]) / Math.max(Math.abs(native.values[j]), 1));
  if (!(worst <= 1e-10)) throw new Error(`${what}: eigenvalues differ from native by ${worst} relative`);
  return worst;
}

// Native: `lbssd spectrum MESH -k K --threads 1`, its printed operator and eigenpair seconds.
const tmp = mkdtempSync(path.join(tmpdir(), 'lbssd-bench-eigen-'));
function native(mesh, k) {
  const spec = path.join(tmp, 'n.spec');
  const out = execFileSync(lbssd, ['spectrum', path.join(dir, mesh), '-k', String(k), '--threads', '1', '-o', spec], { encoding: 'utf8' });
  const ops = Number(out.match(/operators: ([\d.]+) s/)[1]);
  const eig = Number(out.match(/eigenpairs: \d+ in ([\d.]+) s/)[1]);
  return { seconds: ops + eig, spec: readSpec(readFileSync(spec)) };
}

// Node.
const geo = await loadGeometry();
function node(mesh, k) {
  const m = geo.parseMesh(new Uint8Array(readFileSync(path.join(dir, mesh))), mesh);
  const t = process.hrtime.bigint();
  const s = geo.spectrum(m, k);
  const seconds = Number(process.hrtime.bigint() - t) / 1e9;
  m.release();
  return { seconds, values: s.eigenvalues };
}

// Chromium: serve web/ and DIR, import geometry.mjs in the page, time spectrum() there.
const { origin, page, chromiumVersion, close } = await openBenchPage({ title: 'lbssd eigensolver benchmark', webRoot, meshDir: dir });
await page.evaluate(async (o) => {
  const { loadGeometry } = await import(`${o}/geometry.mjs`);
  window.geo = await loadGeometry(`${o}/geometry.wasm`);
}, origin);
async function browser(mesh, k) {
  const r = await page.evaluate(
    async ([o, mesh, k]) => {
      const bytes = new Uint8Array(await (await fetch(`${o}/meshes/${mesh}`)).arrayBuffer());
      const m = window.geo.parseMesh(bytes, mesh);
      const t = performance.now();
      const s = window.geo.spectrum(m, k);
      const ms = performance.now() - t;
      m.release();
      return { ms, values: Array.from(s.eigenvalues) };
    },
    [origin, mesh, k],
  );
  return { seconds: r.ms / 1000, values: r.values };
}

const rows = [];
const load0 = loadavg()[0];
for (const [mesh, k] of cases) {
  const t = { native: [], node: [], chromium: [] };
  let worst = 0;
  for (let r = 0; r < runs; r++) {
    const n = native(mesh, k);
    t.native.push(n.seconds);
    const a = node(mesh, k);
    t.node.push(a.seconds);
    worst = Math.max(worst, checkAgainst(n.spec, a.values, `node ${mesh} k=${k}`));
    const b = await browser(mesh, k);
    t.chromium.push(b.seconds);
    worst = Math.max(worst, checkAgainst(n.spec, b.values, `chromium ${mesh} k=${k}`));
  }
  const n = readSpec(readFileSync(path.join(tmp, 'n.spec'))).n;
  const row = { mesh, vertices: n, k, native: median(t.native), node: median(t.node), chromium: median(t.chromium), worstRelDiff: worst, runs: t };
  rows.push(row);
  console.log(
    `${mesh.padEnd(12)} n=${String(n).padStart(6)} k=${String(k).padStart(3)}  native ${row.native.toFixed(2)} s  node ${row.node.toFixed(2)} s (${(row.node / row.native).toFixed(2)}×)  chromium ${row.chromium.toFixed(2)} s (${(row.chromium / row.native).toFixed(2)}×)  eigenvalues within ${worst.toExponential(1)}`,
  );
}
console.log(
  JSON.stringify({
    ...benchEnvironment({ webRoot, chromiumVersion, load0 }),
    runs,
    rows: rows.map(({ runs: _, ...r }) => r),
  }),
);
await close();
rmSync(tmp, { recursive: true, force: true });
