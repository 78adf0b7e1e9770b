//! A deterministic byte mutator for the stable harness: the same seed gives the same sequence of
//! inputs on every machine.

use lbssd_core::SplitMix64;

/// Integers worth writing over a binary field: boundaries of every width, and counts a hostile
/// header would claim (10^12, 2^32).
const INTERESTING: [u64; 14] = [
    0,
    1,
    2,
    3,
    0x7f,
    0x80,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    1 << 32,
    1_000_000_000_000,
    u64::MAX,
];

/// Tokens a text mutation swaps a number for.
const TOKENS: [&[u8]; 16] = [
    b"0",
    b"-1",
    b"3",
    b"1000000000000",
    b"4294967295",
    b"4294967296",
    b"18446744073709551616",
    b"nan",
    b"inf",
    b"-inf",
    b"1e308",
    b"1e-320",
    b"0.0",
    b"-0",
    b"+",
    b"",
];

/// Fragments a text mutation inserts (format keywords, separators).
const FRAGMENTS: [&[u8]; 14] = [
    b"\n",
    b" ",
    b"#",
    b"\r\n",
    b"OFF\n",
    b"3 0 1 2\n",
    b"f 1 2 3\n",
    b"v 0 0 0\n",
    b"f -1 -2 -3\n",
    b"element vertex 1000000000000\n",
    b"property list uchar int vertex_indices\n",
    b"property float x\n",
    b"end_header\n",
    b"format binary_big_endian 1.0\n",
];

/// The mutator: a seeded generator and the mutation operators.
#[derive(Clone, Debug)]
pub struct Mutator {
    rng: SplitMix64,
}

impl Mutator {
    /// A mutator whose whole output is determined by `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64(seed),
        }
    }

    /// A uniform index below `n` (`n ≥ 1`).
    pub fn below(&mut self, n: usize) -> usize {
        self.rng.below(n.max(1))
    }

    /// Applies one to four mutations to `input`, drawing splices from `corpus`; text mutations
    /// (token swaps, fragment inserts) are used when `text` is set. The result is at most
    /// `max_len` bytes.
    pub fn mutate(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>], text: bool, max_len: usize) {
        let rounds = 1 + self.below(4);
        for _ in 0..rounds {
            let ops = if text { 12 } else { 9 };
            match self.below(ops) {
                0 => self.flip_bit(input),
                1 => self.set_byte(input),
                2 => self.interesting(input),
                3 => self.delete(input),
                4 => self.duplicate(input),
                5 => self.insert_random(input),
                6 => self.truncate(input),
                7 | 8 => self.splice(input, corpus),
                9 => self.swap_number(input),
                10 => self.insert_fragment(input),
                _ => self.duplicate_line(input),
            }
        }
        input.truncate(max_len);
    }

    fn flip_bit(&mut self, b: &mut [u8]) {
        if !b.is_empty() {
            let i = self.below(b.len());
            b[i] ^= 1 << self.below(8);
        }
    }

    fn set_byte(&mut self, b: &mut [u8]) {
        if !b.is_empty() {
            let i = self.below(b.len());
            b[i] = self.rng.next_u64() as u8;
        }
    }

    fn interesting(&mut self, b: &mut [u8]) {
        let width = [1, 2, 4, 8][self.below(4)];
        if b.len() < width {
            return;
        }
        let at = self.below(b.len() - width + 1);
        let v = INTERESTING[self.below(INTERESTING.len())];
        let bytes = if self.below(2) == 0 {
            v.to_le_bytes()
        } else {
            v.to_be_bytes()
        };
        let src = if self.below(2) == 0 {
            &bytes[..width]
        } else {
            &bytes[8 - width..]
        };
        b[at..at + width].copy_from_slice(src);
    }

    fn range(&mut self, len: usize) -> (usize, usize) {
        let start = self.below(len + 1);
        let n = self.below((len - start).min(64) + 1);
        (start, start + n)
    }

    fn delete(&mut self, b: &mut Vec<u8>) {
        let (s, e) = self.range(b.len());
        b.drain(s..e);
    }

    fn duplicate(&mut self, b: &mut Vec<u8>) {
        let (s, e) = self.range(b.len());
        let chunk = b[s..e].to_vec();
        let at = self.below(b.len() + 1);
        b.splice(at..at, chunk);
    }

    fn insert_random(&mut self, b: &mut Vec<u8>) {
        let n = 1 + self.below(16);
        let at = self.below(b.len() + 1);
        let bytes: Vec<u8> = (0..n).map(|_| self.rng.next_u64() as u8).collect();
        b.splice(at..at, bytes);
    }

    fn truncate(&mut self, b: &mut Vec<u8>) {
        let n = self.below(b.len() + 1);
        b.truncate(n);
    }

    fn splice(&mut self, b: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        if corpus.is_empty() {
            return;
        }
        let other = &corpus[self.below(corpus.len())];
        let (s, e) = self.range(other.len());
        let at = self.below(b.len() + 1);
        let end = (at + self.below(e - s + 1)).min(b.len());
        b.splice(at..end, other[s..e].iter().copied());
    }

    fn swap_number(&mut self, b: &mut Vec<u8>) {
        // Up to 8 tries at finding a digit; then replace its whole run.
        for _ in 0..8 {
            if b.is_empty() {
                return;
            }
            let i = self.below(b.len());
            if b[i].is_ascii_digit() {
                let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
                let mut s = i;
                while s > 0 && is_num(b[s - 1]) {
                    s -= 1;
                }
                let mut e = i;
                while e < b.len() && is_num(b[e]) {
                    e += 1;
                }
                let tok = TOKENS[self.below(TOKENS.len())];
                b.splice(s..e, tok.iter().copied());
                return;
            }
        }
    }

    fn insert_fragment(&mut self, b: &mut Vec<u8>) {
        let f = FRAGMENTS[self.below(FRAGMENTS.len())];
        let at = self.line_start(b);
        b.splice(at..at, f.iter().copied());
    }

    fn duplicate_line(&mut self, b: &mut Vec<u8>) {
        let s = self.line_start(b);
        let e = b[s..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |p| s + p + 1);
        let line = b[s..e].to_vec();
        let at = self.line_start(b);
        b.splice(at..at, line);
    }

    /// The start of a random line of `b`.
    fn line_start(&mut self, b: &[u8]) -> usize {
        let i = self.below(b.len() + 1);
        b[..i]
            .iter()
            .rposition(|&c| c == b'\n')
            .map_or(0, |p| p + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_mutants_and_length_bounded() {
        let corpus = vec![b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec()];
        let run = |seed| {
            let mut m = Mutator::new(seed);
            (0..200)
                .map(|_| {
                    let mut x = corpus[0].clone();
                    m.mutate(&mut x, &corpus, true, 64);
                    x
                })
                .collect::<Vec<_>>()
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
        assert!(a.iter().all(|x| x.len() <= 64));
        assert!(a.iter().any(|x| x != &corpus[0]));
    }
}
