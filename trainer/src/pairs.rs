//! Training pairs (Section 3.2): around reference points chosen by geodesic farthest point
//! sampling, positives inside the geodesic ball `B_r(x)` on the same shape and `B_r(η(x))` on the
//! other shape, negatives outside them.
//!
//! Ground truth `η` is "the same vertex id" (all shapes of a class share vertex ids), so a
//! reference vertex `x` has one ball per training shape. Balls are stored as sorted vertex lists
//! (a 2% ball holds a few dozen vertices), not as distance fields.

use crate::nn::SplitMix;
use crate::train::Pair;

/// Geodesic balls around the reference vertices on every training shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Balls {
    /// Reference vertex ids (shared by all shapes of the class).
    pub refs: Vec<u32>,
    /// `members[shape][r]`: the sorted vertices of `shape` within the radius of `refs[r]`.
    pub members: Vec<Vec<Vec<u32>>>,
    /// Vertex count of each shape.
    pub vertices: Vec<usize>,
    /// Column of each shape's vertex 0 in the training feature matrix (shapes are stacked).
    pub offsets: Vec<usize>,
}

impl Balls {
    /// Builds the balls from distance fields: `distance(shape, r)` returns the geodesic distance
    /// from `refs[r]` to every vertex of `shape` (in the units of `radius`).
    pub fn from_distances(
        refs: Vec<u32>,
        vertices: Vec<usize>,
        radius: f64,
        mut distance: impl FnMut(usize, usize) -> Vec<f64>,
    ) -> Self {
        let mut offsets = Vec::with_capacity(vertices.len());
        let mut acc = 0;
        for n in &vertices {
            offsets.push(acc);
            acc += n;
        }
        let members = (0..vertices.len())
            .map(|s| {
                (0..refs.len())
                    .map(|r| {
                        let d = distance(s, r);
                        (0..d.len() as u32)
                            .filter(|&v| d[v as usize] <= radius)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Balls {
            refs,
            members,
            vertices,
            offsets,
        }
    }
}

/// How many pairs of each kind one (shape pair, reference) draw contributes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairMix {
    /// Positives inside the ball on the anchor's own shape.
    pub positive_same: usize,
    /// Positives inside the ball around `η(x)` on the other shape.
    pub positive_cross: usize,
    /// Negatives outside the ball on the anchor's own shape.
    pub negative_same: usize,
    /// Negatives outside the ball on the other shape.
    pub negative_cross: usize,
}

impl PairMix {
    /// 25 of each kind: the paper's 50 positives and 50 negatives per reference point.
    pub const PAPER: PairMix = PairMix {
        positive_same: 25,
        positive_cross: 25,
        negative_same: 25,
        negative_cross: 25,
    };

    /// Pairs per draw.
    pub fn per_draw(&self) -> usize {
        self.positive_same + self.positive_cross + self.negative_same + self.negative_cross
    }
}

/// Draws about `count` pairs: each draw picks an ordered pair of distinct training shapes
/// `(A, B)` (or `A = B` when there is one shape) and a reference `x`, then adds the `mix` of
/// pairs anchored at `x` on `A`. Deterministic for a seed.
///
/// # Panics
/// When `balls` has no shape or no reference (a programming error of the caller).
pub fn sample_pairs(balls: &Balls, count: usize, mix: PairMix, seed: u64) -> Vec<Pair> {
    let shapes = balls.vertices.len();
    assert!(
        shapes > 0 && !balls.refs.is_empty(),
        "no shapes or no references"
    );
    let mut rng = SplitMix(seed);
    let draws = count.div_ceil(mix.per_draw().max(1));
    let mut pairs = Vec::with_capacity(draws * mix.per_draw());
    for _ in 0..draws {
        let a = rng.below(shapes);
        let b = if shapes > 1 {
            (a + 1 + rng.below(shapes - 1)) % shapes
        } else {
            a
        };
        let r = rng.below(balls.refs.len());
        let anchor = (balls.offsets[a] + balls.refs[r] as usize) as u32;
        for (shape, n_pos, n_neg) in [
            (a, mix.positive_same, mix.negative_same),
            (b, mix.positive_cross, mix.negative_cross),
        ] {
            let ball = &balls.members[shape][r];
            let off = balls.offsets[shape];
            let n = balls.vertices[shape];
            for _ in 0..n_pos {
                if ball.is_empty() {
                    break;
                }
                let v = ball[rng.below(ball.len())] as usize;
                pairs.push(Pair {
                    a: anchor,
                    b: (off + v) as u32,
                    positive: true,
                });
            }
            if ball.len() >= n {
                continue; // the ball covers the shape: no negatives exist
            }
            for _ in 0..n_neg {
                // Rejection sampling: balls are a tiny fraction of the shape.
                let v = loop {
                    let v = rng.below(n) as u32;
                    if ball.binary_search(&v).is_err() {
                        break v;
                    }
                };
                pairs.push(Pair {
                    a: anchor,
                    b: (off + v as usize) as u32,
                    positive: false,
                });
            }
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three "shapes" that are paths of 100 vertices; distance = |i − j| (times a per-shape
    /// stretch, so balls differ between shapes).
    fn balls() -> Balls {
        let stretch = [1.0, 1.5, 0.8];
        Balls::from_distances(vec![10, 50, 90], vec![100, 100, 100], 5.0, |s, r| {
            let x = [10.0, 50.0, 90.0][r];
            (0..100)
                .map(|v| (v as f64 - x).abs() * stretch[s])
                .collect()
        })
    }

    #[test]
    fn balls_hold_exactly_the_vertices_within_the_radius() {
        let b = balls();
        assert_eq!(b.members[0][0], (5..=15).collect::<Vec<u32>>());
        assert_eq!(b.members[1][1].len(), 7); // |v - 50| * 1.5 <= 5: 47..=53
        assert_eq!(b.offsets, vec![0, 100, 200]);
    }

    #[test]
    fn pairs_respect_the_balls_and_the_mix() {
        let b = balls();
        let pairs = sample_pairs(&b, 10_000, PairMix::PAPER, 9);
        assert_eq!(pairs.len(), 10_000);
        let shape_of = |c: u32| c as usize / 100;
        let mut pos = 0;
        let mut cross = 0;
        for p in &pairs {
            let (sa, va) = (shape_of(p.a), p.a % 100);
            let (sb, vb) = (shape_of(p.b), p.b % 100);
            let r = b
                .refs
                .iter()
                .position(|&x| x == va)
                .expect("anchor is a reference");
            let inside = b.members[sb][r].contains(&vb);
            assert_eq!(inside, p.positive, "{p:?}");
            pos += usize::from(p.positive);
            cross += usize::from(sa != sb);
        }
        assert_eq!(pos, 5_000);
        assert_eq!(cross, 5_000);
        // Deterministic for a seed, different across seeds.
        assert_eq!(pairs, sample_pairs(&b, 10_000, PairMix::PAPER, 9));
        assert_ne!(pairs, sample_pairs(&b, 10_000, PairMix::PAPER, 10));
    }
}
