// The demo pack (web/demo, written by `lbssd export-web` in web/build.sh; format
// lbssd_trainer::formats::web_pack): the JS reader accepts it and rejects damaged copies, and the
// module reproduces the native core's codes, matches and hit rates on the trained pair (hashes
// and rates in web/demo/expected.json).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { load } from '../lbssd.mjs';
import { readPack, crc32 } from '../pack.mjs';
import { hitRate, top1Rate, mutualCount } from '../correspondence.mjs';

const demoDir = path.join(path.dirname(fileURLToPath(import.meta.url)), '..', 'demo');
const raw = readFileSync(path.join(demoDir, 'demo.lbssdweb'));
const buffer = () => raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.byteLength);
const expected = JSON.parse(readFileSync(path.join(demoDir, 'expected.json'), 'utf8'));
const lb = await load();

/** FNV-1a 64 of bytes, as lbssd_trainer::evaluation::web_demo::Demo::expected_json computes it. */
function fnv(bytes) {
  let h = 0xcbf29ce484222325n;
  for (const b of bytes) h = BigInt.asUintN(64, (h ^ BigInt(b)) * 0x100000001b3n);
  return h.toString(16).padStart(16, '0');
}

test('the JS CRC-32 agrees with the module', () => {
  const bytes = new Uint8Array(raw.subarray(0, 4096));
  assert.equal(crc32(bytes), lb.crc32(bytes));
  assert.equal(crc32(new TextEncoder().encode('123456789')), 0xcbf43926);
});

test('the demo pack reads back with its documented contents', () => {
  const pack = readPack(buffer());
  assert.match(pack.meta.model, /^LBSSD-\d+ trained by lbssd demo's procedural protocol/);
  assert.equal(pack.meta.redistributable, true);
  assert.equal(pack.meta.bits, expected.bits);
  assert.equal((100 * pack.meta.expected.hit1).toFixed(1), expected.expectedHit1);
  assert.equal(pack.shapes.length, 2);
  const [a, b] = pack.shapes;
  assert.equal(a.vertices, expected.verticesA);
  assert.equal(b.vertices, expected.verticesB);
  assert.equal(a.rows.length, a.vertices * a.eigenpairs);
  assert.equal(a.faces.length % 3, 0);
  assert.deepEqual(Array.from(pack.groundTruth.subarray(0, 5)), [0, 1, 2, 3, 4]);
});

test('damaged packs are rejected', () => {
  const flip = (at) => {
    const c = new Uint8Array(buffer());
    c[at] ^= 1;
    return c.buffer;
  };
  assert.throws(() => readPack(flip(0)), /bad magic/);
  assert.throws(() => readPack(flip(8)), /unsupported version/);
  assert.throws(() => readPack(flip(raw.length - 3)), /corrupted \(CRC-32 mismatch\)/);
  assert.throws(() => readPack(buffer().slice(0, raw.length - 8)), /past the end/);
  assert.throws(() => readPack(new Uint8Array(raw)), TypeError);
});

test('encoding and matching the demo pack in WASM reproduces the native core', () => {
  const pack = readPack(buffer());
  const model = lb.loadModel(pack.model);
  const [a, b] = pack.shapes.map((s) => lb.loadSpectrum(s.eigenvalues, s.rows));
  const ca = model.encode(a);
  const cb = model.encode(b);
  assert.equal(fnv(ca.bytes), expected.codesAHash);
  assert.equal(fnv(cb.bytes), expected.codesBHash);
  const ab = lb.match(ca, cb);
  const ba = lb.match(cb, ca);
  assert.equal(fnv(new Uint8Array(ab.index.buffer)), expected.aToBHash);
  assert.equal(fnv(new Uint8Array(ba.index.buffer)), expected.bToAHash);
  // The page's measurements, with the native values export-web wrote.
  assert.equal((100 * hitRate(ca, cb, pack.groundTruth, 1)).toFixed(1), expected.hit1);
  assert.equal((100 * top1Rate(ab, pack.groundTruth)).toFixed(1), expected.top1);
  assert.equal(mutualCount(ab, ba), expected.mutual);
  for (const x of [a, b, model]) x.release();
  assert.equal(lb.liveCount(), 0);
});
