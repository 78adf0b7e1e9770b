// bench-page.mjs — what the browser benchmarks (bench-eigen.mjs, bench-correspond.mjs) share: a
// loopback server for web/ and a folder of meshes (under /meshes/), a headless Chromium page on
// it, and the median of repeated timings. Not part of the npm package.
import { readFileSync, mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:http';
import { tmpdir, loadavg } from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

/** The median of a non-empty list of numbers. */
export const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};

/**
 * Serves `webRoot` (and `meshDir` under /meshes/) on 127.0.0.1 and opens an empty page titled
 * `title` (at /blank.html) in headless Chromium (`$CHROMIUM`, else /usr/bin/chromium) with a
 * fresh profile. Returns `{ origin, page, chromiumVersion, close }`; `close()` ends the browser
 * and the server and removes the profile.
 */
export async function openBenchPage({ title, webRoot, meshDir }) {
  const server = createServer((req, res) => {
    const url = new URL(req.url, 'http://127.0.0.1');
    if (url.pathname === '/blank.html') {
      res.writeHead(200, { 'content-type': 'text/html' }).end(`<!doctype html><title>${title}</title>`);
      return;
    }
    const [root, rel] = url.pathname.startsWith('/meshes/')
      ? [meshDir, url.pathname.slice(8)]
      : [webRoot, url.pathname.slice(1) || 'index.html'];
    let body;
    try {
      body = readFileSync(path.resolve(root, rel));
    } catch {
      res.writeHead(404).end();
      return;
    }
    const type = rel.endsWith('.wasm') ? 'application/wasm' : rel.endsWith('.mjs') ? 'text/javascript' : 'text/html';
    res.writeHead(200, { 'content-type': type }).end(body);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  const origin = `http://127.0.0.1:${server.address().port}`;
  const profile = mkdtempSync(path.join(tmpdir(), 'lbssd-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
  });
  const page = await context.newPage();
  await page.goto(`${origin}/blank.html`);
  const chromiumVersion = context.browser()?.version() ?? (await page.evaluate(() => navigator.userAgent));
  return {
    origin,
    page,
    chromiumVersion,
    async close() {
      await context.close();
      server.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** The fields every benchmark's JSON line starts with: versions, module sizes, load before/after. */
export function benchEnvironment({ webRoot, chromiumVersion, load0 }) {
  return {
    node: process.version,
    chromium: chromiumVersion,
    geometryWasmBytes: readFileSync(path.join(webRoot, 'geometry.wasm')).length,
    lbssdWasmBytes: readFileSync(path.join(webRoot, 'lbssd.wasm')).length,
    loadAverage: [load0, loadavg()[0]],
  };
}
