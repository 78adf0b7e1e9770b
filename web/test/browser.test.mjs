// The demo page in headless Debian Chromium (playwright-core, executablePath /usr/bin/chromium),
// served from a tiny static server on 127.0.0.1 (ephemeral port). Checks, against the native
// results that web/run-tests.sh wrote:
// - the default page shows the packed trained pair with the hit rates `lbssd export-web`
//   measured (web/demo/expected.json) and draws both shapes;
// - two meshes uploaded through the file inputs (web/out/upload: worm_a.obj, worm_b.ply) give
//   what `lbssd spectrum`, `lbssd encode` and `lbssd match` give on the same files with the same
//   model: eigenvalues to 1e-10 relative, codes equal except bits whose native pre-activation is
//   within PRE_ACTIVATION_TOLERANCE of zero, raw matches equal wherever both codes are; the
//   refined map equals `lbssd correspond`'s map.txt (REFINED_MAP_TOLERANCE) and the page shows
//   its orientation check with the CLI's numbers; both saved files are in the CLI's formats;
// - a mesh with inconsistently oriented faces: the page shows the CLI's refusal and the raw matches;
// - a broken file shows the CLI's error message; a mesh over the size limit is refused naming it;
// - no request leaves the page's origin, and none at all is made after the page has loaded;
// - the page works offline from `python3 -m http.server` and from the npm package (`npm pack`,
//   unpacked, served on its own).
// Screenshots of every state go to web/out/screenshots/. CHROMIUM overrides the browser path.
import { test, after, before } from 'node:test';
import assert from 'node:assert/strict';
import { createServer } from 'node:http';
import { readFile, mkdtemp, mkdir, rm, writeFile } from 'node:fs/promises';
import { execFileSync, spawn } from 'node:child_process';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { readSpec, readNpy, readCodes } from './native-files.mjs';

const webRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const upload = path.join(webRoot, 'out', 'upload');
const shots = path.join(webRoot, 'out', 'screenshots');

/**
 * Largest |pre-activation| (of the native batched encoder) at which a bit computed in the
 * browser may differ from `lbssd encode`'s: the WASM eigenvectors differ from the native ones in
 * the last digits (no FMA, other summation order), and the core's f32 encoder rounds
 * differently from the batched one. Measured on the test pair: see web/README.md.
 */
const PRE_ACTIVATION_TOLERANCE = 1e-3;
/**
 * Vertices of A whose refined image may differ from `lbssd correspond`'s when every code is
 * equal: measured 0 of 1,682 on the test pair (web/README.md, "Browser against native"). The
 * initial map is then computed from identical inputs except the odd descriptors, and ZoomOut's
 * nearest-neighbour searches run in f32 on eigenvectors that differ from native in the last
 * digits, so a near-tie could in principle go the other way; none does here, and the test
 * asserts exactly that.
 */
const REFINED_MAP_TOLERANCE = 0;
/** Eigenvalues: |λ_wasm − λ_native| ≤ 1e-10 · max(|λ_native|, 1) (λ₀ ≈ 0 of a closed mesh). */
const EIGENVALUE_TOLERANCE = 1e-10;

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.wasm': 'application/wasm',
  '.json': 'application/json',
};

/** Serves files under `root` (GET only, no directory listing, no path escapes). */
function serve(root) {
  const server = createServer(async (req, res) => {
    try {
      const url = new URL(req.url, 'http://127.0.0.1');
      const rel = decodeURIComponent(url.pathname === '/' ? '/index.html' : url.pathname);
      const file = path.resolve(root, '.' + rel);
      if (req.method !== 'GET' || !file.startsWith(root + path.sep)) {
        res.writeHead(404).end();
        return;
      }
      const body = await readFile(file);
      res.writeHead(200, { 'content-type': TYPES[path.extname(file)] ?? 'application/octet-stream' }).end(body);
    } catch {
      res.writeHead(404).end();
    }
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

const servers = [];
async function origin(root) {
  const server = await serve(root);
  servers.push(server);
  return `http://127.0.0.1:${server.address().port}`;
}

const userDataDir = await mkdtemp(path.join(tmpdir(), 'lbssd-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  acceptDownloads: true,
  // Tall enough that the side panel (its table of numbers) is whole in the screenshots.
  viewport: { width: 1280, height: 1200 },
  args: [
    '--no-sandbox',
    '--disable-gpu',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
    '--no-first-run',
    '--disable-quic',
    // WebGL without a GPU: ANGLE on SwiftShader (software), which --disable-gpu otherwise turns off.
    '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader',
  ],
});
let currentRequestHandler = null;
context.on('request', (r) => currentRequestHandler?.(r));
before(async () => mkdir(shots, { recursive: true }));
after(async () => {
  await context.close();
  for (const s of servers) s.close();
  await rm(userDataDir, { recursive: true, force: true });
});

const expected = JSON.parse(await readFile(path.join(webRoot, 'demo', 'expected.json'), 'utf8'));
/** Eigenpairs the page computes for a refined map: `lbssd correspond`'s max(120, s). */
const refineK = Math.max(120, expected.eigenpairs);

/**
 * Opens the page, waits until it has loaded (status "done"), and returns it with its request
 * log: every request, and those made after loading (`late`). blob: and data: URLs are the
 * page's own memory (the saved file), not network requests.
 */
async function openPage(base) {
  const page = await context.newPage();
  const log = { problems: [], foreign: [], late: [], loaded: false };
  page.on('pageerror', (e) => log.problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') log.problems.push(`console error: ${m.text()}`);
  });
  const onRequest = (r) => {
    const url = r.url();
    if (url.startsWith('blob:') || url.startsWith('data:')) return;
    if (!url.startsWith(base + '/')) log.foreign.push(url);
    if (log.loaded) log.late.push(url);
  };
  page.on('request', onRequest);
  // The context sees requests of workers too (module scripts and fetches of the Web Worker).
  currentRequestHandler = onRequest;
  await page.goto(`${base}/index.html`);
  await page.waitForSelector('#status[data-state="done"], #status[data-state="error"]', { timeout: 120_000 });
  assert.equal(await page.getAttribute('#status', 'data-state'), 'done', await page.textContent('#status'));
  log.loaded = true;
  return { page, log };
}

const text = async (page, id) => (await page.textContent(id)).trim();

/** The page made no request to another origin, none after loading, and logged no error; closes it. */
async function closeClean(page, log) {
  assert.deepEqual(log.foreign, [], 'the page must work offline (only its own origin)');
  assert.deepEqual(log.late, [], 'no request after the page has loaded (a person\'s meshes stay in the page)');
  assert.deepEqual(log.problems, []);
  await page.close();
}

/** Share of lit pixels in the left and right halves of the 3D view. */
async function coverage(page) {
  await page.waitForTimeout(500); // a few animation frames
  return page.evaluate(() => {
    const c = document.querySelector('#view canvas');
    const off = document.createElement('canvas');
    off.width = 200;
    off.height = 100;
    const g = off.getContext('2d');
    g.drawImage(c, 0, 0, 200, 100);
    const d = g.getImageData(0, 0, 200, 100).data;
    const lit = [0, 0];
    for (let y = 0; y < 100; y++) {
      for (let x = 0; x < 200; x++) {
        const i = 4 * (y * 200 + x);
        if (d[i] + d[i + 1] + d[i + 2] > 3 * 60) lit[x < 100 ? 0 : 1]++;
      }
    }
    return lit.map((n) => n / 10000);
  });
}

async function checkDefault(page) {
  assert.equal(await text(page, '#vertices'), `${expected.verticesA} / ${expected.verticesB}`);
  assert.match(await text(page, '#hit1'), new RegExp(`^${expected.hit1.replace('.', '\\.')}% `));
  assert.equal(await text(page, '#top1'), `${expected.top1}%`);
  assert.equal(await text(page, '#mutual'), `${expected.mutual} of ${expected.verticesA}`);
  assert.match(await text(page, '#expected'), new RegExp(`^hit@1% ${expected.expectedHit1.replace('.', '\\.')}%, Fig5 ${expected.expectedFig5.replace('.', '\\.')} of 100 \\(mean over ${expected.expectedPairs} test pairs`));
  assert.match(await text(page, '#note'), /trained by lbssd demo's procedural protocol/);
  assert.equal(await page.getAttribute('body', 'data-webgl'), 'ok');
  const cov = await coverage(page);
  assert.ok(cov[0] > 0.03 && cov[1] > 0.03, `shape coverage per half: ${cov}`);
}

test('the default page shows the trained pair with the native hit rates', async () => {
  const base = await origin(webRoot);
  const { page, log } = await openPage(base);
  await checkDefault(page);
  await page.screenshot({ path: path.join(shots, '1-default.png') });
  await closeClean(page, log);
});

test('two uploaded meshes give what lbssd spectrum, encode, match and correspond give', async () => {
  const base = await origin(webRoot);
  const { page, log } = await openPage(base);
  await page.setInputFiles('#file-a', path.join(upload, 'worm_a.obj'));
  await page.setInputFiles('#file-b', path.join(upload, 'worm_b.ply'));
  await page.click('#run');
  // The eigensolver's progress reaches the page while it runs.
  await page.waitForFunction(() => window.lbssdDemo.progress.some((p) => p.stage === 'lanczos') || document.querySelector('#status').dataset.state !== 'computing', null, { timeout: 120_000 });
  await page.screenshot({ path: path.join(shots, '2-computing.png') });
  await page.waitForSelector('#status[data-state="result"], #status[data-state="failed"]', { timeout: 300_000 });
  assert.equal(await page.getAttribute('#status', 'data-state'), 'result', await text(page, '#error'));
  const progress = await page.evaluate(() => window.lbssdDemo.progress);
  const lanczos = progress.filter((p) => p.stage === 'lanczos');
  assert.ok(lanczos.length >= 4, `${lanczos.length} Lanczos progress reports`);
  assert.ok(lanczos.every((p) => p.total > 0 && p.done <= p.total && p.wanted === refineK));
  // ZoomOut's steps reach the page: 0 … 21 steps of the schedule 20 → 120 step 5, then the map
  // of every vertex (the iterations run on 2,000 samples, more than this mesh has, so on all).
  const zoom = progress.filter((p) => p.stage === 'correspondence-refinement' && p.total > 1);
  assert.ok(zoom.length >= 10, `${zoom.length} refinement progress reports`);
  assert.equal(zoom.at(-1).done, zoom.at(-1).total);
  assert.equal(await page.getAttribute('body', 'data-view'), 'refined');
  assert.equal(await page.getAttribute('body', 'data-webgl'), 'ok');
  const cov = await coverage(page);
  assert.ok(cov[0] > 0.03 && cov[1] > 0.03, `shape coverage per half: ${cov}`);
  await page.screenshot({ path: path.join(shots, '3-uploaded.png') });

  const own = await page.evaluate(() => {
    const o = window.lbssdDemo.own;
    return {
      eigenvalues: o.eigenvalues.map((e) => Array.from(e)),
      codes: o.codes.map((c) => Array.from(c.bytes)),
      bits: o.codes[0].bits,
      ab: Array.from(o.ab.index),
      abDistance: Array.from(o.ab.distance),
      checksums: o.checksums,
      vertices: o.vertices,
      refined: Array.from(o.refined.map),
      initial: Array.from(o.refined.initial),
      method: o.refined.method,
    };
  });
  const names = ['worm_a', 'worm_b'];
  const specs = await Promise.all(names.map(async (n) => readSpec(await readFile(path.join(upload, `${n}.spec`)))));
  // The same meshes were parsed: the .spec's mesh checksum is the page's.
  specs.forEach((s, i) => assert.equal(own.checksums[i], s.checksum.toString(16).padStart(16, '0'), `${names[i]} checksum`));
  // Eigenvalues.
  let worstEig = 0;
  specs.forEach((s, i) => {
    assert.equal(own.eigenvalues[i].length, s.k);
    for (let j = 0; j < s.k; j++) {
      const d = Math.abs(own.eigenvalues[i][j] - s.values[j]) / Math.max(Math.abs(s.values[j]), 1);
      worstEig = Math.max(worstEig, d);
    }
  });
  assert.ok(worstEig <= EIGENVALUE_TOLERANCE, `eigenvalues differ by ${worstEig.toExponential(2)} relative`);
  // Codes: a bit may differ only where the native pre-activation is within the tolerance of 0.
  const bits = own.bits;
  const cb = bits / 8;
  const differing = [new Set(), new Set()];
  let flipped = 0;
  let worstFlip = 0;
  let nearZero = 0; // native bits whose pre-activation is within the tolerance: the ones that may flip
  for (let s = 0; s < 2; s++) {
    const native = readCodes(await readFile(path.join(upload, `${names[s]}.codes`)));
    const pre = readNpy(await readFile(path.join(upload, `${names[s]}_pre.npy`)));
    assert.equal(native.bits, bits);
    assert.deepEqual(pre.shape, [native.count, bits]);
    for (let v = 0; v < native.count; v++) {
      for (let i = 0; i < bits; i++) {
        if (Math.abs(pre.at(v, i)) <= PRE_ACTIVATION_TOLERANCE) nearZero++;
        const a = (own.codes[s][v * cb + (i >> 3)] >> (i & 7)) & 1;
        const b = (native.bytes[v * cb + (i >> 3)] >> (i & 7)) & 1;
        if (a !== b) {
          const z = Math.abs(pre.at(v, i));
          flipped++;
          worstFlip = Math.max(worstFlip, z);
          differing[s].add(v);
          assert.ok(z <= PRE_ACTIVATION_TOLERANCE, `${names[s]} vertex ${v} bit ${i}: pre-activation ${z} flipped`);
        }
      }
    }
  }
  // Raw matches: equal for every query whose code is equal, unless a differing target code is
  // the winner on either side (then the two runs minimise over different sets).
  const nativeLines = (await readFile(path.join(upload, 'corr.txt'), 'utf8')).trimEnd().split('\n');
  assert.equal(nativeLines.length, own.vertices[0]);
  let compared = 0;
  nativeLines.forEach((line, q) => {
    const [j, d] = line.split(' ').map(Number);
    if (differing[0].has(q) || differing[1].has(j) || differing[1].has(own.ab[q])) return;
    compared++;
    assert.equal(own.ab[q], j, `query ${q}`);
    assert.equal(own.abDistance[q], d, `query ${q} distance`);
  });
  // The refined map: lbssd correspond's map.txt on the same files and model.
  const nativeMap = (await readFile(path.join(upload, 'map.txt'), 'utf8')).trimEnd().split('\n').map(Number);
  assert.equal(nativeMap.length, own.vertices[0]);
  assert.equal(own.method, 'ZoomOut + orientation cue');
  const mapDiffers = nativeMap.filter((j, q) => own.refined[q] !== j).length;
  const rawVsRefined = own.refined.filter((j, q) => own.ab[q] !== j).length;
  if (flipped === 0) assert.ok(mapDiffers <= REFINED_MAP_TOLERANCE, `${mapDiffers} refined images differ from lbssd correspond's`);
  // The orientation check as the CLI printed it.
  const cli = (await readFile(path.join(upload, 'correspond.stdout'), 'utf8')).match(/([\d.]+)% of A's area keeps its orientation, ([\d.]+)% is turned over/);
  assert.ok(cli, 'lbssd correspond printed its orientation check');
  assert.match(await text(page, '#refinement'), new RegExp(`^ZoomOut \\+ orientation cue .*: ${cli[1].replace('.', '\\.')}% of A's area keeps its orientation, ${cli[2].replace('.', '\\.')}% is turned over`));
  const summary = {
    eigenvalueMaxRelDiff: worstEig,
    eigenpairs: refineK,
    refinedCompared: nativeMap.length,
    refinedDiffering: mapDiffers,
    refinedMovedFromRaw: rawVsRefined,
    bitsCompared: 2 * own.vertices[0] * bits,
    bitsWithinTolerance: nearZero,
    bitsFlipped: flipped,
    worstFlippedPreActivation: worstFlip,
    verticesWithFlips: [differing[0].size, differing[1].size],
    matchesCompared: compared,
    matchesTotal: nativeLines.length,
  };
  console.log(`# upload vs native: ${JSON.stringify(summary)}`);
  await writeFile(path.join(webRoot, 'out', 'upload-vs-native.json'), JSON.stringify(summary, null, 1));
  assert.ok(compared >= 0.9 * nativeLines.length, `only ${compared} matches comparable`);

  // The saved files: the refined map in lbssd correspond's format, the raw matches in lbssd match's.
  const saveAs = async (button, name) => {
    const [download] = await Promise.all([page.waitForEvent('download'), page.click(button)]);
    assert.equal(download.suggestedFilename(), name);
    const p = path.join(webRoot, 'out', name);
    await download.saveAs(p);
    return (await readFile(p, 'utf8')).trimEnd().split('\n');
  };
  const savedMap = await saveAs('#save', 'worm_a_to_worm_b.map.txt');
  assert.equal(savedMap.length, own.vertices[0]);
  savedMap.forEach((l, q) => assert.equal(l, `${own.refined[q]}`));
  const savedRaw = await saveAs('#save-raw', 'worm_a_to_worm_b.corr.txt');
  assert.equal(savedRaw.length, own.vertices[0]);
  savedRaw.forEach((l, q) => assert.equal(l, `${own.ab[q]} ${own.abDistance[q]}`));
  // The raw matches stay one click away.
  await page.check('#show-raw');
  assert.equal(await page.getAttribute('body', 'data-view'), 'raw');
  await page.waitForTimeout(500); // a few animation frames
  await page.screenshot({ path: path.join(shots, '3b-uploaded-raw.png') });
  await page.uncheck('#show-raw');
  assert.equal(await page.getAttribute('body', 'data-view'), 'refined');

  await closeClean(page, log);
});

test('a mesh with inconsistently oriented faces: the CLI\'s refusal on the page, raw matches kept', async () => {
  const base = await origin(webRoot);
  const { page, log } = await openPage(base);
  const cliError = (await readFile(path.join(upload, 'flip.stderr'), 'utf8')).trim();
  assert.match(cliError, /^lbssd: error: worm_flip\.obj: faces are not consistently oriented/);
  await page.setInputFiles('#file-a', path.join(upload, 'worm_flip.obj'));
  await page.setInputFiles('#file-b', path.join(upload, 'worm_b.ply'));
  await page.click('#run');
  await page.waitForSelector('#status[data-state="result"], #status[data-state="failed"]', { timeout: 300_000 });
  assert.equal(await page.getAttribute('#status', 'data-state'), 'result', await text(page, '#error'));
  assert.equal(await page.getAttribute('#refinement', 'data-state'), 'refused');
  assert.equal(await text(page, '#refinement'), `not refined: ${cliError.replace(/^lbssd: error: /, '')} — the raw Hamming matches are shown and saved`);
  assert.equal(await page.getAttribute('body', 'data-view'), 'raw');
  assert.equal(await page.isDisabled('#save'), true);
  assert.equal(await page.isDisabled('#save-raw'), false);
  await page.screenshot({ path: path.join(shots, '3c-inconsistent-orientation.png') });
  await closeClean(page, log);
});

test('a broken file (dropped) shows the CLI message; a mesh over the limit is refused naming it', async () => {
  const base = await origin(webRoot);
  const { page, log } = await openPage(base);
  const cliError = (await readFile(path.join(upload, 'broken.stderr'), 'utf8')).trim();
  assert.match(cliError, /^lbssd: error: /);
  // This time by drag and drop: both files dropped at once, A first.
  const files = await Promise.all(['broken.off', 'worm_b.ply'].map(async (n) => ({ name: n, data: Array.from(await readFile(path.join(upload, n))) })));
  const dt = await page.evaluateHandle((fs) => {
    const t = new DataTransfer();
    for (const f of fs) t.items.add(new File([new Uint8Array(f.data)], f.name));
    return t;
  }, files);
  await page.dispatchEvent('#drop', 'drop', { dataTransfer: dt });
  assert.equal(await text(page, '#progress-text'), 'A: broken.off, B: worm_b.ply');
  assert.deepEqual(await page.evaluate(() => ['file-a', 'file-b'].map((id) => document.getElementById(id).files[0]?.name)), ['broken.off', 'worm_b.ply']);
  await page.click('#run');
  await page.waitForSelector('#status[data-state="result"], #status[data-state="failed"]', { timeout: 120_000 });
  assert.equal(await page.getAttribute('#status', 'data-state'), 'failed');
  assert.equal(await text(page, '#error'), cliError.replace(/^lbssd: error: /, ''));
  // The packed pair stays on screen.
  await checkDefault(page);
  await page.screenshot({ path: path.join(shots, '4-broken-file.png') });

  const max = Number(await text(page, '#max-vertices'));
  let big = `OFF\n${max + 1} 1 0\n`;
  for (let i = 0; i <= max; i++) big += `${i} 0 ${i % 2}\n`;
  big += '3 0 1 2\n';
  await page.setInputFiles('#file-a', { name: 'big.off', mimeType: 'text/plain', buffer: Buffer.from(big) });
  await page.click('#run');
  await page.waitForSelector('#status[data-state="failed"]', { timeout: 120_000 });
  assert.equal(
    await text(page, '#error'),
    `big.off: ${max + 1} vertices is more than this page's limit of ${max} vertices (the lbssd command line has no limit)`,
  );
  await page.screenshot({ path: path.join(shots, '5-too-large.png') });
  await closeClean(page, log);
});

/** `python3 -m http.server` on 127.0.0.1 (ephemeral port) serving `root`; resolves to its origin. */
function pythonServer(root) {
  const py = spawn('python3', ['-u', '-m', 'http.server', '--bind', '127.0.0.1', '--directory', root, '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
  const stop = () => py.kill();
  return new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`python3 -m http.server did not start: ${out}`)), 20_000);
    py.on('error', reject);
    py.on('exit', (code) => reject(new Error(`python3 -m http.server exited (${code}): ${out}`)));
    py.stdout.on('data', (d) => {
      out += d;
      const m = /port (\d+)/.exec(out);
      if (m) {
        clearTimeout(timer);
        resolve({ base: `http://127.0.0.1:${m[1]}`, stop });
      }
    });
    py.stderr.on('data', () => {}); // its request log
  });
}

test('the page works offline from python3 -m http.server', async () => {
  const { base, stop } = await pythonServer(webRoot);
  try {
    const { page, log } = await openPage(base);
    await checkDefault(page);
    await page.screenshot({ path: path.join(shots, '6-python-http-server.png') });
    await closeClean(page, log);
  } finally {
    stop();
  }
});

test('the page works offline from the npm package', async () => {
  const dir = await mkdtemp(path.join(tmpdir(), 'lbssd-npm-'));
  try {
    const out = execFileSync('npm', ['pack', '--silent', '--pack-destination', dir], { cwd: webRoot, encoding: 'utf8' });
    const tarball = path.join(dir, out.trim().split('\n').pop());
    execFileSync('tar', ['-xzf', tarball, '-C', dir]);
    const base = await origin(path.join(dir, 'package'));
    const { page, log } = await openPage(base);
    await checkDefault(page);
    await page.screenshot({ path: path.join(shots, '7-from-npm-package.png') });
    await closeClean(page, log);
  } finally {
    await rm(dir, { recursive: true, force: true });
  }
});
