//! Training pairs (Section 3.2): around reference points chosen by geodesic farthest point
//! sampling, positives inside the geodesic ball `B_r(x)` on the same shape and `B_r(η(x))` on the
//! other shape, negatives outside them.
//!
//! Ground truth `η` comes from a class-wide template: a reference is a template point, and each
//! training shape of its class has its own vertex for it ([`Balls::anchors`]). With the "same
//! vertex id" ground truth (SCAPE, TOSCA: all shapes of a class share vertex ids) the template
//! point is the vertex id itself, so a reference vertex `x` has one ball per training shape of
//! its class. Shapes of different
//! classes (TOSCA's cat, dog, …) never form a pair: each class has its own references. Balls are stored as sorted vertex lists
//! (a 2% ball holds a few dozen vertices), not as distance fields.

use super::train::Pair;
use lbssd_core::SplitMix64 as SplitMix;

/// Geodesic balls around the reference vertices on every training shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Balls {
    /// `refs[c]`: the reference template points of class `c` (with the same-vertex-id ground
    /// truth, the reference vertex ids, shared by all its shapes).
    pub refs: Vec<Vec<u32>>,
    /// `anchors[shape][r]`: the vertex of `shape` at reference `refs[class_of[shape]][r]`, when
    /// the ground truth is a template correspondence; `None` for the same-vertex-id ground truth
    /// (the anchor is the reference itself). See [`Balls::anchor`].
    pub anchors: Option<Vec<Vec<u32>>>,
    /// The class of each shape (an index into `refs`).
    pub class_of: Vec<usize>,
    /// `members[shape][r]`: the sorted vertices of `shape` within the radius of
    /// the anchor of reference `r` on `shape` ([`Balls::anchor`]).
    pub members: Vec<Vec<Vec<u32>>>,
    /// `near[shape][r]`: the sorted vertices within the outer radius of the "near negative"
    /// annulus around the same reference (a superset of `members[shape][r]`; equal to it when
    /// no annulus is used). Near negatives are `near \ members`.
    pub near: Vec<Vec<Vec<u32>>>,
    /// `hard[shape][r]`: "hard negative" candidates of reference `r` on `shape` — vertices
    /// outside `near[shape][r]` whose inputs are closest to the reference's own
    /// ([`hard_pool`]). Empty when no hard negatives are used.
    pub hard: Vec<Vec<Vec<u32>>>,
    /// Vertex count of each shape.
    pub vertices: Vec<usize>,
    /// Column of each shape's vertex 0 in the training feature matrix (shapes are stacked).
    pub offsets: Vec<usize>,
}

impl Balls {
    /// Builds the balls of one class from distance fields: `distance(shape, r)` returns the
    /// geodesic distance from `refs[r]` to every vertex of `shape` (in the units of `radius`).
    /// `near_radius` (≥ `radius`) bounds the near-negative annulus.
    pub fn from_distances(
        refs: Vec<u32>,
        vertices: Vec<usize>,
        radius: f64,
        near_radius: f64,
        mut distance: impl FnMut(usize, usize) -> Vec<f64>,
    ) -> Self {
        let mut offsets = Vec::with_capacity(vertices.len());
        let mut acc = 0;
        for n in &vertices {
            offsets.push(acc);
            acc += n;
        }
        let (members, near) = (0..vertices.len())
            .map(|s| {
                (0..refs.len())
                    .map(|r| {
                        let d = distance(s, r);
                        within(d.len(), |v| d[v], radius, near_radius)
                    })
                    .unzip()
            })
            .unzip();
        Balls {
            class_of: vec![0; vertices.len()],
            refs: vec![refs],
            anchors: None,
            members,
            near,
            hard: Vec::new(),
            vertices,
            offsets,
        }
    }

    /// The vertex of `shape` at its class's reference `r` (`refs[class_of[shape]][r]` itself
    /// unless [`Balls::anchors`] is set).
    pub fn anchor(&self, shape: usize, r: usize) -> u32 {
        match &self.anchors {
            Some(a) => a[shape][r],
            None => self.refs[self.class_of[shape]][r],
        }
    }

    /// The shapes of class `c`, ascending.
    pub fn class_shapes(&self, c: usize) -> Vec<usize> {
        (0..self.class_of.len())
            .filter(|&s| self.class_of[s] == c)
            .collect()
    }
}

/// The sorted vertices `v < n` with `d(v) ≤ radius` and those with `d(v) ≤ near_radius`, in one
/// pass over the distances.
pub fn within(
    n: usize,
    d: impl Fn(usize) -> f64,
    radius: f64,
    near_radius: f64,
) -> (Vec<u32>, Vec<u32>) {
    let near_radius = near_radius.max(radius);
    let (mut ball, mut near) = (Vec::new(), Vec::new());
    for v in 0..n {
        let x = d(v);
        if x <= near_radius {
            near.push(v as u32);
            if x <= radius {
                ball.push(v as u32);
            }
        }
    }
    (ball, near)
}

/// The `k` vertices of one shape outside `exclude` (sorted) whose input vectors are nearest, in
/// squared Euclidean distance, to the reference vertex's own: `sq_dist(v)` gives that
/// distance for every vertex `v < n`. Sorted ascending by vertex id; fewer than `k` when fewer
/// vertices lie outside `exclude`. Ties are broken by the lower vertex id.
pub fn hard_pool(n: usize, sq_dist: impl Fn(usize) -> f32, exclude: &[u32], k: usize) -> Vec<u32> {
    let mut cand: Vec<(f32, u32)> = (0..n as u32)
        .filter(|v| exclude.binary_search(v).is_err())
        .map(|v| (sq_dist(v as usize), v))
        .collect();
    let k = k.min(cand.len());
    if k == 0 {
        return Vec::new();
    }
    let order = |a: &(f32, u32), b: &(f32, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    cand.select_nth_unstable_by(k - 1, order);
    let mut out: Vec<u32> = cand[..k].iter().map(|c| c.1).collect();
    out.sort_unstable();
    out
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
    /// Of each side's negatives, how many are drawn from the near annulus
    /// ([`Balls::near`] minus the ball) instead of the whole rest of the shape (fewer when the
    /// annulus is empty: then they come from the rest of the shape).
    pub near_negatives: usize,
    /// Of each side's negatives, how many (after the near ones) are drawn from the hard
    /// candidates [`Balls::hard`] (fewer when a shape has none: then uniform).
    pub hard_negatives: usize,
}

impl PairMix {
    /// 25 of each kind: the paper's 50 positives and 50 negatives per reference point.
    pub const PAPER: PairMix = PairMix {
        positive_same: 25,
        positive_cross: 25,
        negative_same: 25,
        negative_cross: 25,
        near_negatives: 0,
        hard_negatives: 0,
    };

    /// Pairs per draw.
    pub fn per_draw(&self) -> usize {
        self.positive_same + self.positive_cross + self.negative_same + self.negative_cross
    }
}

/// Draws about `count` pairs: each draw picks a training shape `A` uniformly, a distinct shape
/// `B` of the same class (or `A = B` when the class has one training shape) and a reference `x`
/// of that class, then adds the `mix` of pairs anchored at `x` on `A`. Deterministic for a seed.
///
/// # Panics
/// When `balls` has no shape or a class without references (a programming error of the caller).
pub fn sample_pairs(balls: &Balls, count: usize, mix: PairMix, seed: u64) -> Vec<Pair> {
    let shapes = balls.vertices.len();
    assert!(
        shapes > 0 && balls.class_of.iter().all(|&c| !balls.refs[c].is_empty()),
        "no shapes or no references"
    );
    let classes: Vec<Vec<usize>> = (0..balls.refs.len())
        .map(|c| balls.class_shapes(c))
        .collect();
    let mut rng = SplitMix(seed);
    let draws = count.div_ceil(mix.per_draw().max(1));
    let mut pairs = Vec::with_capacity(draws * mix.per_draw());
    for _ in 0..draws {
        let a = rng.below(shapes);
        let class = &classes[balls.class_of[a]];
        let b = if class.len() > 1 {
            let pa = class
                .iter()
                .position(|&s| s == a)
                .expect("a is in its class");
            class[(pa + 1 + rng.below(class.len() - 1)) % class.len()]
        } else {
            a
        };
        let refs = &balls.refs[balls.class_of[a]];
        let r = rng.below(refs.len());
        let anchor = (balls.offsets[a] + balls.anchor(a, r) as usize) as u32;
        for (shape, n_pos, n_neg) in [
            (a, mix.positive_same, mix.negative_same),
            (b, mix.positive_cross, mix.negative_cross),
        ] {
            let ball = &balls.members[shape][r];
            let near = &balls.near[shape][r];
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
            let annulus = near.len() > ball.len();
            let hard: &[u32] = balls.hard.get(shape).map_or(&[], |h| &h[r]);
            for i in 0..n_neg {
                // Rejection sampling: the ball is a small part of the shape (and of a near
                // annulus at least twice its radius).
                let from_near = annulus && i < mix.near_negatives;
                let from_hard = !from_near
                    && !hard.is_empty()
                    && (mix.near_negatives..mix.near_negatives + mix.hard_negatives).contains(&i);
                let v = loop {
                    let v = if from_near {
                        near[rng.below(near.len())]
                    } else if from_hard {
                        hard[rng.below(hard.len())]
                    } else {
                        rng.below(n) as u32
                    };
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
        Balls::from_distances(vec![10, 50, 90], vec![100, 100, 100], 5.0, 20.0, |s, r| {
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
        assert_eq!(b.near[0][0], (0..=30).collect::<Vec<u32>>());
    }

    /// Checks that every negative of `pairs` on the fixture lies outside its ball; returns the
    /// number of negatives and how many of them are in `set(shape, reference)`.
    fn negatives_in<'a>(
        b: &'a Balls,
        pairs: &[Pair],
        set: impl Fn(usize, usize) -> &'a [u32],
    ) -> (usize, usize) {
        let (mut inside, mut negatives) = (0, 0);
        for p in pairs.iter().filter(|p| !p.positive) {
            let (sb, va, vb) = (p.b as usize / 100, p.a % 100, p.b % 100);
            let r = b.refs[0].iter().position(|&x| x == va).unwrap();
            assert!(!b.members[sb][r].contains(&vb), "{p:?}");
            inside += usize::from(set(sb, r).contains(&vb));
            negatives += 1;
        }
        (negatives, inside)
    }

    /// Near negatives lie in the annulus (outside the ball, inside the outer radius), in the
    /// requested number per side; the other negatives and all positives are as before.
    #[test]
    fn near_negatives_come_from_the_annulus() {
        let b = balls();
        let mix = PairMix {
            near_negatives: 10,
            ..PairMix::PAPER
        };
        let pairs = sample_pairs(&b, 10_000, mix, 4);
        let (negatives, near) = negatives_in(&b, &pairs, |s, r| &b.near[s][r]);
        assert_eq!(negatives, 5_000);
        // 10 of every 25 by construction (2,000), plus the uniform draws that land in the
        // annulus (about a quarter of these 100-vertex paths).
        assert!(near >= 2_000, "{near}");
        let plain = sample_pairs(&b, 10_000, PairMix::PAPER, 4);
        let plain_near = plain
            .iter()
            .filter(|p| !p.positive)
            .filter(|p| {
                let r = b.refs[0].iter().position(|&x| x == p.a % 100).unwrap();
                b.near[p.b as usize / 100][r].contains(&(p.b % 100))
            })
            .count();
        // Without near negatives only the uniform share (about 1,250) lands there: 10 of 25
        // draws moved into the annulus add about 2,000 × 3/4.
        assert!(near >= plain_near + 1_000, "{near} vs {plain_near}");
    }

    /// The pool is the `k` nearest by the given distance among the vertices outside `exclude`,
    /// sorted by id, ties to the lower id.
    #[test]
    fn hard_pool_picks_the_nearest_outside_the_exclusion() {
        // Distances of 10 vertices to a reference: v and 9 − v look alike (a mirror).
        let d = |v: usize| (v.min(9 - v) as f32 - 1.0).abs();
        // Excluded: the reference's surroundings 0..=3.
        let pool = hard_pool(10, d, &[0, 1, 2, 3], 3);
        // Outside: 4..=9 with distances 3, 3, 2, 1, 0, 1 → nearest 8 (0), then 7 and 9 (1).
        assert_eq!(pool, vec![7, 8, 9]);
        // k larger than what is left; nothing left.
        assert_eq!(hard_pool(10, d, &[0, 1, 2, 3], 50).len(), 6);
        assert!(hard_pool(3, d, &[0, 1, 2], 5).is_empty());
        // Equal distances: the lower id wins.
        assert_eq!(hard_pool(6, |_| 1.0, &[], 2), vec![0, 1]);
    }

    /// Hard negatives come from the pool, in the requested number per side after the near ones;
    /// without pools the draws are exactly the plain ones.
    #[test]
    fn hard_negatives_come_from_the_pools() {
        let mut b = balls();
        let mix = PairMix {
            near_negatives: 10,
            hard_negatives: 5,
            ..PairMix::PAPER
        };
        let near_only = PairMix {
            hard_negatives: 0,
            ..mix
        };
        assert_eq!(
            sample_pairs(&b, 5_000, mix, 3),
            sample_pairs(&b, 5_000, near_only, 3),
            "no pools: hard negatives fall back to uniform draws, the same stream"
        );
        // Pools: two vertices far outside each reference's annulus (references 10, 50, 90).
        let far = [vec![60, 61], vec![0, 1], vec![30, 31]];
        b.hard = (0..3).map(|_| far.to_vec()).collect();
        let pairs = sample_pairs(&b, 10_000, mix, 3);
        let (negatives, hard) = negatives_in(&b, &pairs, |s, r| &b.hard[s][r]);
        assert_eq!(negatives, 5_000);
        // 5 of every 25 by construction (1,000), plus rare uniform hits on the two pool vertices.
        assert!((1_000..1_100).contains(&hard), "{hard}");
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
            let r = b.refs[0]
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

    /// Two classes: shape 0 alone in class 0, shapes 1 and 2 in class 1 with other references.
    /// No pair crosses classes, anchors are the class's references, and the lone shape pairs
    /// with itself.
    #[test]
    fn pairs_stay_within_a_class() {
        let mut b = balls();
        b.class_of = vec![0, 1, 1];
        b.refs = vec![vec![10, 50, 90], vec![20, 60, 80]];
        let pairs = sample_pairs(&b, 4_000, PairMix::PAPER, 3);
        let shape_of = |c: u32| c as usize / 100;
        let mut seen = [0usize; 3];
        for p in &pairs {
            let (sa, sb) = (shape_of(p.a), shape_of(p.b));
            assert_eq!(b.class_of[sa], b.class_of[sb], "{p:?}");
            assert!(b.refs[b.class_of[sa]].contains(&(p.a % 100)), "{p:?}");
            seen[sa] += 1;
        }
        assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
    }
}
