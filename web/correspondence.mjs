// correspondence.mjs — what the page measures and saves about a correspondence, in plain JS (no
// module needed): hit rates against a ground truth with the evaluation's conventions
// (trainer/src/evaluation/metrics.rs), mutual pairs, the colours that show a match, and the
// correspondence text file of `lbssd match` and the map file of `lbssd correspond`.

const POPCOUNT = new Uint8Array(256).map((_, i) => {
  let c = 0;
  for (let x = i; x; x >>= 1) c += x & 1;
  return c;
});

/** Hamming distance between code `i` of `a` and code `j` of `b` (Descriptors of equal width). */
function hamming(a, i, b, j) {
  const s = a.bits / 8;
  let d = 0;
  const x = a.bytes;
  const y = b.bytes;
  for (let k = 0; k < s; k++) d += POPCOUNT[x[i * s + k] ^ y[j * s + k]];
  return d;
}

/**
 * The CMC hit rate at `percent` % of B's vertices: the share of A's vertices whose true match
 * `truth[i]` has an expected rank (closer + 1 + tied/2, ties at their expectation) of at most
 * max(1, percent/100 · |B|) — `Ranks::hit_rate` of the trainer, on every vertex of A.
 * @param {{bits: number, bytes: Uint8Array, count: number}} a codes of A
 * @param {{bits: number, bytes: Uint8Array, count: number}} b codes of B
 * @param {Uint32Array} truth for each vertex of A its vertex of B
 * @param {number} percent
 */
export function hitRate(a, b, truth, percent) {
  if (a.bits !== b.bits) throw new RangeError(`codes of ${a.bits} and ${b.bits} bits`);
  if (truth.length !== a.count) throw new RangeError(`${truth.length} truth entries for ${a.count} vertices`);
  const limit = Math.max(1, (percent / 100) * b.count);
  let hits = 0;
  for (let i = 0; i < a.count; i++) {
    const dt = hamming(a, i, b, truth[i]);
    let closer = 0;
    let equal = 0;
    for (let j = 0; j < b.count; j++) {
      const d = hamming(a, i, b, j);
      if (d < dt) closer++;
      else if (d === dt) equal++;
    }
    if (closer + 1 + (equal - 1) / 2 <= limit) hits++;
  }
  return hits / Math.max(1, a.count);
}

/** Share of A's vertices whose top-1 match (`ab.index`) is the true vertex. */
export function top1Rate(ab, truth) {
  let hits = 0;
  for (let i = 0; i < truth.length; i++) if (ab.index[i] === truth[i]) hits++;
  return hits / Math.max(1, truth.length);
}

/** Pairs (i, j) with ab[i] = j and ba[j] = i. */
export function mutualCount(ab, ba) {
  let m = 0;
  for (let i = 0; i < ab.index.length; i++) if (ba.index[ab.index[i]] === i) m++;
  return m;
}

/** Colours of A by position in its bounding box (RGB in 0.15–1), Float32Array 3 per vertex. */
export function positionColours(positions) {
  const n = positions.length / 3;
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let v = 0; v < n; v++) {
    for (let k = 0; k < 3; k++) {
      lo[k] = Math.min(lo[k], positions[3 * v + k]);
      hi[k] = Math.max(hi[k], positions[3 * v + k]);
    }
  }
  const c = new Float32Array(3 * n);
  for (let v = 0; v < n; v++) {
    for (let k = 0; k < 3; k++) c[3 * v + k] = 0.15 + (0.85 * (positions[3 * v + k] - lo[k])) / (hi[k] - lo[k] || 1);
  }
  return c;
}

/**
 * Colours through a map: vertex j of the mapped shape takes the colour of its image
 * `map.index[j]` (or `map[j]` for a plain array) in the coloured shape. B from A with `ba`, or,
 * as `lbssd correspond --ply` does, A from B (coloured by position) with a map A → B.
 */
export function matchedColours(coloursA, ba) {
  const index = ba.index ?? ba;
  const c = new Float32Array(3 * index.length);
  for (let j = 0; j < index.length; j++) c.set(coloursA.subarray(3 * index[j], 3 * index[j] + 3), 3 * j);
  return c;
}

/**
 * The correspondence text of `lbssd match`: one line per vertex of A, in A's vertex order,
 * `"<matched vertex of B> <Hamming distance>\n"` (0-based ids).
 */
export function correspondenceText(ab) {
  const lines = new Array(ab.index.length);
  for (let i = 0; i < ab.index.length; i++) lines[i] = `${ab.index[i]} ${ab.distance[i]}\n`;
  return lines.join('');
}

/**
 * The map file of `lbssd correspond` (docs/formats.md): one line per vertex of A, in A's vertex
 * order, `"<0-based vertex of B>\n"`.
 * @param {Uint32Array | number[]} map
 */
export function mapText(map) {
  const lines = new Array(map.length);
  for (let i = 0; i < map.length; i++) lines[i] = `${map[i]}\n`;
  return lines.join('');
}
