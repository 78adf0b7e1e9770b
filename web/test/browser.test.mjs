// The demo page in headless Debian Chromium (playwright-core, executablePath /usr/bin/chromium):
// serves web/ from a tiny static server on 127.0.0.1 (ephemeral port), waits for the page's
// result, checks the displayed match counts against the native core's (web/demo/expected.json,
// written by web/build.sh), checks the 3D view drew the shapes, and saves a screenshot to
// web/out/screenshot.png. CHROMIUM overrides the browser path.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { createServer } from 'node:http';
import { readFile, mkdtemp, mkdir, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { chromium } from 'playwright-core';

const webRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.wasm': 'application/wasm',
  '.json': 'application/json',
};

/** Serves files under web/ (GET only, no directory listing, no path escapes). */
function serve() {
  const server = createServer(async (req, res) => {
    try {
      const url = new URL(req.url, 'http://127.0.0.1');
      const rel = decodeURIComponent(url.pathname === '/' ? '/index.html' : url.pathname);
      const file = path.resolve(webRoot, '.' + rel);
      if (req.method !== 'GET' || !file.startsWith(webRoot + path.sep)) {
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

const server = await serve();
const origin = `http://127.0.0.1:${server.address().port}`;
const userDataDir = await mkdtemp(path.join(tmpdir(), 'lbssd-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1280, height: 720 },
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
after(async () => {
  await context.close();
  server.close();
  await rm(userDataDir, { recursive: true, force: true });
});

test('the demo page matches the native core and renders both shapes', async () => {
  const expected = JSON.parse(await readFile(path.join(webRoot, 'demo', 'expected.json'), 'utf8'));
  const page = await context.newPage();
  const problems = [];
  const foreign = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });
  page.on('request', (r) => {
    if (!r.url().startsWith(origin + '/')) foreign.push(r.url());
  });
  await page.goto(`${origin}/index.html`);
  await page.waitForSelector('#status[data-state="done"], #status[data-state="error"]', { timeout: 60_000 });
  const status = await page.textContent('#status');
  assert.equal(await page.getAttribute('#status', 'data-state'), 'done', status);

  const text = async (id) => (await page.textContent(id)).trim();
  assert.equal(await text('#correct'), String(expected.correct));
  assert.equal(await text('#mutual'), String(expected.mutual));
  assert.equal(await text('#vertices'), `${expected.verticesA} / ${expected.verticesB}`);
  for (const id of ['#encode-ms', '#match-ms']) {
    const ms = Number(await text(id));
    assert.ok(Number.isFinite(ms) && ms >= 0, `${id} shows ${ms}`);
  }
  assert.match(await text('#note'), /untrained demo model/);

  // The 3D view: WebGL came up and both halves of the canvas hold shape pixels.
  assert.equal(await page.getAttribute('body', 'data-webgl'), 'ok');
  await page.waitForTimeout(500); // a few animation frames
  const coverage = await page.evaluate(() => {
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
        // background is #1a1a1a; count clearly brighter pixels
        if (d[i] + d[i + 1] + d[i + 2] > 3 * 60) lit[x < 100 ? 0 : 1]++;
      }
    }
    return lit.map((n) => n / 10000);
  });
  assert.ok(coverage[0] > 0.05 && coverage[1] > 0.05, `shape coverage per half: ${coverage}`);

  await mkdir(path.join(webRoot, 'out'), { recursive: true });
  await page.screenshot({ path: path.join(webRoot, 'out', 'screenshot.png') });
  assert.deepEqual(foreign, [], 'the page must work offline (only its own origin)');
  assert.deepEqual(problems, []);
  await page.close();
});
