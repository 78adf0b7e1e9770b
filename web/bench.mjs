// Benchmark of the WASM module in Node next to the native core, on the same inputs.
//   node bench.mjs DIR    (DIR from `lbssd-wasm-native bench DIR`; web/bench.sh does both)
// Matching: 10k × 10k 64-bit codes, top-1 (lbssd_core::nearest_all in both). Encoding: the
// the benchmark's 150-100-80-64 model (docs/benchmarks.md), s = 300, 2,000 vertices. Best of 15 runs each, single thread.
// The results must be bit-identical to the native ones, or the benchmark fails.
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { load, Descriptors } from './lbssd.mjs';

const dir = process.argv[2];
if (!dir) {
  console.error('usage: node bench.mjs DIR');
  process.exit(2);
}
const file = (n) => {
  const b = readFileSync(path.join(dir, n));
  return new Uint8Array(b.buffer, b.byteOffset, b.byteLength).slice();
};
const native = JSON.parse(readFileSync(path.join(dir, 'native.json'), 'utf8'));
const lb = await load();

/** CPU time of this (the main) thread in ns from /proc/thread-self/schedstat, or null. */
function threadCpuNs() {
  try {
    return Number(readFileSync('/proc/thread-self/schedstat', 'utf8').split(' ')[0]);
  } catch {
    return null;
  }
}

/** Best wall-clock and thread-CPU seconds of `reps` runs of `fn`, and the last result. */
function bestOf(reps, fn) {
  let wall = Infinity;
  let cpu = Infinity;
  let out;
  for (let i = 0; i < reps; i++) {
    const c0 = threadCpuNs();
    const t = process.hrtime.bigint();
    out = fn();
    wall = Math.min(wall, Number(process.hrtime.bigint() - t) / 1e9);
    const c1 = threadCpuNs();
    cpu = c0 === null || c1 === null ? NaN : Math.min(cpu, (c1 - c0) / 1e9);
  }
  return [wall, cpu, out];
}

function sameBytes(a, b) {
  return a.length === b.length && a.every((x, i) => x === b[i]);
}

// Matching through the JS API (copies in and out included).
const q = new Descriptors(64, file('match_q.bin'));
const db = new Descriptors(64, file('match_db.bin'));
const [matchS, matchCpu, m] = bestOf(15, () => lb.match(q, db));
const expectIndex = new Uint32Array(file('match_index.u32').buffer);
if (!sameBytes(m.index, expectIndex)) throw new Error('WASM match indices differ from the native core');
const pairs = q.count * db.count;

// Encoding: spectrum load (copy + finiteness check) and encode.
const model = lb.loadModel(file('encode_model.lbssd'));
const eig = new Float32Array(file('encode_eig.f32').buffer);
const rows = new Float32Array(file('encode_rows.f32').buffer);
const [encodeS, encodeCpu, codes] = bestOf(15, () => {
  const s = lb.loadSpectrum(eig, rows);
  const c = model.encode(s);
  s.release();
  return c;
});
if (!sameBytes(codes.bytes, file('encode_codes.bin'))) throw new Error('WASM codes differ from the native core');
const vertices = rows.length / eig.length;

const fmt = (x) => x.toLocaleString('en-US', { maximumFractionDigits: 0 });
const row = (what, nat, wasm, unit) =>
  console.log(`${what.padEnd(44)} ${fmt(nat).padStart(15)} ${fmt(wasm).padStart(15)} ${(100 * wasm / nat).toFixed(1).padStart(7)}%  ${unit}`);
console.log(`lbssd WASM benchmark (Node ${process.version}), results bit-identical to native`);
console.log('Throughput from thread CPU time (not counting waits for a core on a shared machine); wall time after it.');
console.log(`${''.padEnd(44)} ${'native'.padStart(15)} ${'wasm (node)'.padStart(15)} ${'ratio'.padStart(8)}`);
const mName = `match top-1, ${q.count}×${db.count}, 64-bit`;
const eName = `encode, ${native.encode.layers}, s = ${eig.length}`;
row(mName, native.match.pairsPerCpuSecond, pairs / matchCpu, 'pairs/CPU-s');
row(`  wall clock`, native.match.pairsPerSecond, pairs / matchS, 'pairs/s');
row(eName, native.encode.verticesPerCpuSecond, vertices / encodeCpu, 'vertices/CPU-s');
row(`  wall clock`, native.encode.verticesPerSecond, vertices / encodeS, 'vertices/s');
console.log(
  JSON.stringify({
    wasmBytes: readFileSync(new URL('./lbssd.wasm', import.meta.url)).length,
    match: {
      nativePairsPerCpuSecond: native.match.pairsPerCpuSecond,
      wasmPairsPerCpuSecond: Math.round(pairs / matchCpu),
      cpuRatio: pairs / matchCpu / native.match.pairsPerCpuSecond,
      wallRatio: pairs / matchS / native.match.pairsPerSecond,
    },
    encode: {
      nativeVerticesPerCpuSecond: native.encode.verticesPerCpuSecond,
      wasmVerticesPerCpuSecond: Math.round(vertices / encodeCpu),
      cpuRatio: vertices / encodeCpu / native.encode.verticesPerCpuSecond,
      wallRatio: vertices / encodeS / native.encode.verticesPerSecond,
    },
  }),
);
model.release();
