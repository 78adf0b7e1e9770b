// Node test of the JS API: descriptors and matches bit-identical to the native core, and every
// bad input throws. Fixtures come from the native core at test-setup time:
//   core/wasm/target/native/lbssd-wasm-native fixture web/out/fixtures   (web/run-tests.sh does it)
// LBSSD_FIXTURES overrides the directory. A missing fixture directory fails the test.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, existsSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { load, Descriptors, LbssdError, ErrorCode, MAX_TOP_K } from '../lbssd.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const fixtures = process.env.LBSSD_FIXTURES ?? path.join(here, '..', 'out', 'fixtures');

function read(dir, name) {
  const b = readFileSync(path.join(dir, name));
  return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
}
const f32 = (b) => new Float32Array(b.slice().buffer);
const u32 = (b) => new Uint32Array(b.slice().buffer);

const lb = await load();

test('fixtures exist (generate them with lbssd-wasm-native fixture DIR)', () => {
  assert.ok(existsSync(path.join(fixtures, 'manifest.json')), `no fixtures in ${fixtures}`);
});

const manifest = existsSync(path.join(fixtures, 'manifest.json'))
  ? JSON.parse(readFileSync(path.join(fixtures, 'manifest.json'), 'utf8'))
  : { k: 5, cases: [] };

test('the fixtures cover every descriptor width', () => {
  assert.deepEqual(manifest.cases.map((c) => c.bits).sort((a, b) => a - b), [16, 32, 64, 128, 192, 256]);
});

for (const c of manifest.cases) {
  test(`bit-identical to the native core: ${c.name}`, () => {
    const dir = path.join(fixtures, c.name);
    const model = lb.loadModel(read(dir, 'model.lbssd'));
    assert.equal(model.bits, c.bits);
    assert.equal(model.eigenpairs, c.eigenpairs);
    assert.equal(model.widths.at(-1), c.bits);
    const sa = lb.loadSpectrum(f32(read(dir, 'eig_a.f32')), f32(read(dir, 'rows_a.f32')));
    const sb = lb.loadSpectrum(f32(read(dir, 'eig_b.f32')), f32(read(dir, 'rows_b.f32')));
    assert.equal(sa.vertices, c.verticesA);
    assert.equal(sb.vertices, c.verticesB);

    const ca = model.encode(sa);
    const cb = model.encode(sb);
    assert.equal(ca.count, c.verticesA);
    assert.deepEqual(ca.bytes, read(dir, 'codes_a.bin'));
    assert.deepEqual(cb.bytes, read(dir, 'codes_b.bin'));
    // The codes are not degenerate (all equal would make the match checks vacuous).
    assert.ok(new Set(Array.from({ length: ca.count }, (_, v) => ca.hex(v))).size > ca.count / 4);

    const m = lb.match(ca, cb);
    assert.deepEqual(m.index, u32(read(dir, 'nearest_index.u32')));
    assert.deepEqual(m.distance, u32(read(dir, 'nearest_distance.u32')));

    const t = lb.topK(ca, cb, manifest.k);
    assert.equal(t.k, manifest.k);
    assert.deepEqual(t.index, u32(read(dir, 'topk_index.u32')));
    assert.deepEqual(t.distance, u32(read(dir, 'topk_distance.u32')));
    // top-1 of topK is the match; lists are sorted by (distance, index).
    const t1 = lb.topK(ca, cb, 1);
    assert.deepEqual(t1.index, m.index);
    for (let q = 0; q < ca.count; q++) {
      for (let j = 1; j < t.k; j++) {
        const [d0, d1] = [t.distance[q * t.k + j - 1], t.distance[q * t.k + j]];
        assert.ok(d0 < d1 || (d0 === d1 && t.index[q * t.k + j - 1] < t.index[q * t.k + j]));
      }
    }
    sa.release();
    sb.release();
    model.release();
    assert.equal(lb.liveCount(), 0, 'buffers or objects leaked');
  });
}

function expectLbssd(fn, code, pattern) {
  assert.throws(fn, (e) => {
    assert.ok(e instanceof LbssdError, `expected LbssdError, got ${e}`);
    assert.equal(e.codeName, Object.keys(ErrorCode).find((k) => ErrorCode[k] === code));
    if (pattern) assert.match(e.message, pattern);
    return true;
  });
}

const case64 = manifest.cases.find((c) => c.bits === 64);

test('corrupted, truncated and foreign model files throw', () => {
  const good = read(path.join(fixtures, case64.name), 'model.lbssd');
  const flipped = good.slice();
  flipped[good.length - 7] ^= 0x40;
  expectLbssd(() => lb.loadModel(flipped), ErrorCode.CHECKSUM_MISMATCH, /CRC-32/);
  expectLbssd(() => lb.loadModel(good.subarray(0, good.length - 1)), ErrorCode.TRUNCATED, /truncated/);
  expectLbssd(() => lb.loadModel(good.subarray(0, 10)), ErrorCode.TRUNCATED);
  const foreign = good.slice();
  foreign[0] = 0x50;
  expectLbssd(() => lb.loadModel(foreign), ErrorCode.BAD_MAGIC, /magic/);
  const version = good.slice();
  version[8] = 9;
  expectLbssd(() => lb.loadModel(version), ErrorCode.UNSUPPORTED_VERSION, /version 9/);
  const trailing = new Uint8Array(good.length + 1);
  trailing.set(good);
  expectLbssd(() => lb.loadModel(trailing), ErrorCode.MALFORMED);
  expectLbssd(() => lb.loadModel(new Uint8Array(0)), ErrorCode.TRUNCATED);
  assert.throws(() => lb.loadModel('not bytes'), TypeError);
  assert.equal(lb.liveCount(), 0);
});

test('bad spectra throw with the offending value named', () => {
  const dir = path.join(fixtures, case64.name);
  const eig = f32(read(dir, 'eig_a.f32'));
  const rows = f32(read(dir, 'rows_a.f32'));
  const s = eig.length;
  const nanRows = rows.slice();
  nanRows[3 * s + 7] = NaN;
  expectLbssd(() => lb.loadSpectrum(eig, nanRows), ErrorCode.NON_FINITE, /vertex 3, eigenpair 7\) is NaN/);
  const infEig = eig.slice();
  infEig[2] = -Infinity;
  expectLbssd(() => lb.loadSpectrum(infEig, rows), ErrorCode.NON_FINITE, /eigenvalue 2 is -infinity/);
  expectLbssd(() => lb.loadSpectrum(eig, rows.subarray(0, rows.length - 1)), ErrorCode.DIMENSION_MISMATCH, /not a multiple/);
  expectLbssd(() => lb.loadSpectrum(new Float32Array(0), rows), ErrorCode.EMPTY);
  assert.throws(() => lb.loadSpectrum(Array.from(eig), rows), TypeError);
  assert.throws(() => lb.loadSpectrum(eig, new Float64Array(rows)), TypeError);
  // A spectrum with a different number of eigenpairs than the model consumes.
  const model = lb.loadModel(read(dir, 'model.lbssd'));
  const short = lb.loadSpectrum(eig.subarray(0, s - 1), rows.subarray(0, 10 * (s - 1)));
  assert.throws(() => model.encode(short), /consumes exactly/);
  short.release();
  assert.throws(() => short.release(), /released/);
  const full = lb.loadSpectrum(eig, rows);
  model.release();
  assert.throws(() => model.encode(full), /released/);
  assert.throws(() => model.release(), /released/);
  full.release();
  assert.equal(lb.liveCount(), 0);
});

test('bad matching inputs throw', () => {
  const d64 = new Descriptors(64, new Uint8Array(80));
  const d32 = new Descriptors(32, new Uint8Array(40));
  assert.throws(() => new Descriptors(48, new Uint8Array(12)), RangeError);
  assert.throws(() => new Descriptors(64, new Uint8Array(12)), /not a multiple of 8/);
  assert.throws(() => lb.match(d64, d32), /64-bit codes but the database has 32-bit/);
  assert.throws(() => lb.match(d64, new Descriptors(64, new Uint8Array(0))), /empty/);
  assert.throws(() => lb.match(d64, {}), TypeError);
  assert.throws(() => lb.topK(d64, d64, 0), RangeError);
  assert.throws(() => lb.topK(d64, d64, MAX_TOP_K + 1), RangeError);
  assert.throws(() => lb.topK(d64, d64, 2.5), RangeError);
  // k larger than the database gives every entry, in order.
  const t = lb.topK(d64, new Descriptors(64, new Uint8Array(16)), 5);
  assert.equal(t.k, 2);
  assert.deepEqual(Array.from(t.index.subarray(0, 2)), [0, 1]);
  assert.equal(lb.liveCount(), 0);
});

test('the raw exports reject bad addresses, lengths, widths and handles', () => {
  const x = lb.exports;
  const err = () => ({ code: x.lbssd_error_code() });
  assert.equal(x.lbssd_free(12345), -1);
  assert.equal(err().code, ErrorCode.BAD_BUFFER);
  const q = x.lbssd_alloc(64) >>> 0;
  const oi = x.lbssd_alloc(32) >>> 0;
  const od = x.lbssd_alloc(32) >>> 0;
  assert.ok(q && oi && od);
  assert.equal(x.lbssd_match(48, q, 8, q, 8, oi, od), -1);
  assert.equal(err().code, ErrorCode.BAD_ARGUMENT);
  assert.equal(x.lbssd_match(64, q, 9, q, 8, oi, od), -1, 'queries past the buffer end');
  assert.equal(err().code, ErrorCode.BAD_BUFFER);
  assert.equal(x.lbssd_match(64, q + 8, 7, q, 8, oi, od), -1, 'address inside a buffer');
  assert.equal(err().code, ErrorCode.BAD_BUFFER);
  assert.equal(x.lbssd_match(64, q, 8, q, 8, oi, oi), -1, 'aliased outputs');
  assert.equal(err().code, ErrorCode.BAD_ARGUMENT);
  assert.equal(x.lbssd_match(64, q, 8, q, 8, oi, od), 0, 'a valid call succeeds and clears the error');
  assert.equal(err().code, ErrorCode.OK);
  assert.equal(x.lbssd_encode(999, 998, oi), -1);
  assert.equal(err().code, ErrorCode.BAD_HANDLE);
  assert.equal(x.lbssd_release(999), -1);
  assert.equal(x.lbssd_model_dim(999, 0), -1);
  for (const p of [q, oi, od]) assert.equal(x.lbssd_free(p), 0);
  // An impossible allocation fails cleanly (address 0, OUT_OF_MEMORY), without trapping.
  assert.equal(x.lbssd_alloc(0xfffffff0) >>> 0, 0);
  assert.equal(err().code, ErrorCode.OUT_OF_MEMORY);
  assert.equal(lb.liveCount(), 0);
});

test('crc32 is the zlib CRC', () => {
  assert.equal(lb.crc32(new TextEncoder().encode('123456789')), 0xcbf43926);
  assert.equal(lb.crc32(new Uint8Array(0)), 0);
});

test('memory is reused: repeated encode and match do not grow the module memory', () => {
  const dir = path.join(fixtures, case64.name);
  const model = lb.loadModel(read(dir, 'model.lbssd'));
  const eig = f32(read(dir, 'eig_a.f32'));
  const rows = f32(read(dir, 'rows_a.f32'));
  const run = () => {
    const s = lb.loadSpectrum(eig, rows);
    const c = model.encode(s);
    lb.match(c, c);
    s.release();
  };
  run();
  const before = lb.exports.memory.buffer.byteLength;
  for (let i = 0; i < 20; i++) run();
  assert.equal(lb.exports.memory.buffer.byteLength, before);
  model.release();
  assert.equal(lb.liveCount(), 0);
});
