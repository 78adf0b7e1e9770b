// web/ as an npm package: `npm pack --dry-run` lists exactly the package's files (the modules,
// their .wasm files, TypeScript declarations, the demo page and its procedural pack), every
// `exports` target is in it, the declarations type-check against a consumer (tsc, strict), and
// the prepack check refuses a pack that must not be redistributed.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import { readFileSync, writeFileSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { crc32 } from '../pack.mjs';

const webRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const pkg = JSON.parse(readFileSync(path.join(webRoot, 'package.json'), 'utf8'));

test('npm pack --dry-run lists the package files and every exports target', () => {
  const out = execFileSync('npm', ['pack', '--dry-run', '--json', '--silent'], { cwd: webRoot, encoding: 'utf8' });
  const json = JSON.parse(out.slice(out.indexOf('[')));
  const files = new Set(json[0].files.map((f) => f.path));
  for (const f of ['package.json', 'README.md', 'lbssd.mjs', 'lbssd.d.ts', 'lbssd.wasm', 'geometry.mjs', 'geometry.d.ts', 'geometry.wasm', 'worker.mjs', 'index.html', 'demo.mjs', 'demo/demo.lbssdweb', 'vendor/three.module.js']) {
    assert.ok(files.has(f), `${f} is not in the package`);
  }
  for (const f of files) {
    assert.ok(!/^(test|out|node_modules)\//.test(f) && !f.startsWith('demo/expected'), `${f} should not be packed`);
  }
  const targets = Object.values(pkg.exports).flatMap((t) => (typeof t === 'string' ? [t] : Object.values(t)));
  for (const t of targets) assert.ok(files.has(t.replace(/^\.\//, '')), `exports target ${t} is not packed`);
  const wasm = json[0].files.find((f) => f.path === 'lbssd.wasm');
  assert.ok(wasm.size <= 65536, `lbssd.wasm is ${wasm.size} bytes, over the 64 KiB budget`);
});

test('the TypeScript declarations type-check against a consumer', () => {
  const tsc = path.join(webRoot, 'node_modules', '.bin', 'tsc');
  const r = spawnSync(tsc, ['-p', path.join(webRoot, 'test', 'tsconfig.json')], { cwd: webRoot, encoding: 'utf8' });
  assert.equal(r.status, 0, `tsc failed:\n${r.stdout}${r.stderr}`);
});

/** A minimal pack (META, MODL, one SHAP) in the layout of trainer/src/formats/web_pack.rs. */
function tinyPack(meta) {
  const enc = new TextEncoder();
  const shape = new Uint8Array(16 + 4 + 3 * 3 * 4 + 3 * 4 + 4 + 3 * 4);
  const sv = new DataView(shape.buffer);
  [3, 1, 1, 1].forEach((x, i) => sv.setUint32(4 * i, x, true));
  shape[16] = 0x61; // name "a"
  sv.setFloat32(20 + 12, 1, true);
  sv.setFloat32(20 + 28, 1, true);
  [0, 1, 2].forEach((x, i) => sv.setUint32(56 + 4 * i, x, true));
  const sections = [['META', enc.encode(JSON.stringify(meta))], ['MODL', new Uint8Array([1, 2, 3])], ['SHAP', shape]];
  let offset = Math.ceil((16 + 16 * sections.length) / 8) * 8;
  const placed = sections.map(([tag, body]) => {
    const at = offset;
    offset = Math.ceil((offset + body.length) / 8) * 8;
    return { tag, body, at };
  });
  const out = new Uint8Array(offset);
  const v = new DataView(out.buffer);
  out.set(enc.encode('LBSSDWEB'));
  v.setUint16(8, 1, true);
  v.setUint32(12, sections.length, true);
  placed.forEach(({ tag, body, at }, i) => {
    out.set(enc.encode(tag), 16 + 16 * i);
    v.setUint32(20 + 16 * i, at, true);
    v.setUint32(24 + 16 * i, body.length, true);
    v.setUint32(28 + 16 * i, crc32(body), true);
    out.set(body, at);
  });
  return out;
}

test('the prepack check refuses a pack that must not be redistributed', () => {
  const dir = mkdtempSync(path.join(tmpdir(), 'lbssd-pack-'));
  try {
    const run = (meta) => {
      const p = path.join(dir, 'p.lbssdweb');
      writeFileSync(p, tinyPack(meta));
      return spawnSync(process.execPath, [path.join(webRoot, 'check-pack.mjs'), p], { encoding: 'utf8' });
    };
    const scape = run({ title: 'lbssd demo: SCAPE (local build, not redistributable)', model: 'm', shapes: 's', redistributable: false });
    assert.equal(scape.status, 1);
    assert.match(scape.stderr, /must not be redistributed/);
    const unmarked = run({ title: 'old pack', model: 'm', shapes: 's' });
    assert.equal(unmarked.status, 1, 'a pack that does not say it is redistributable is refused too');
    const ok = run({ title: 'procedural', model: 'm', shapes: 's', redistributable: true });
    assert.equal(ok.status, 0, ok.stderr);
    // And the package's own pack passes.
    const own = spawnSync(process.execPath, [path.join(webRoot, 'check-pack.mjs')], { encoding: 'utf8' });
    assert.equal(own.status, 0, own.stderr);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
