//! Consistency across a collection of shapes: a map `A → B` checked against the maps that go
//! through a third shape `C` of the same collection (`A → C → B`, [`compose`]). How far two maps
//! into the same shape disagree ([`disagreement`]), the candidate the others agree with most
//! ([`consensus`]), and the whole collection's maps chosen that way
//! ([`correspond_collection`]; [`OwnMaps`] and [`choose_routes`] when the own maps are needed
//! on their own as well). None of it reads a ground truth: a pair whose own map went wrong
//! (a pose the pair's codes do not bridge) is outvoted when most routes through the other shapes
//! agree on another map.
//!
//! Conventions as in [`super::mapping`]: a map `A → B` is one 0-based index into B per vertex of
//! A; masses are lumped vertex areas (any common scale: only their ratios enter); positions are
//! in the mesh's own units.

use super::mapping::{correspond, refine_map, CorrespondParams, Correspondence, MapError};
use super::mapping::{MapShape, Start};

/// The map `A → C` that follows `ab: A → B`, then `bc: B → C`.
///
/// # Panics
/// When an index of `ab` is not below `bc.len()`.
pub fn compose(ab: &[u32], bc: &[u32]) -> Vec<u32> {
    ab.iter().map(|&y| bc[y as usize]).collect()
}

/// The mass-weighted mean Euclidean distance on B between the images of each vertex of A under
/// two maps `m1`, `m2: A → B`, divided by `√area` of B (`positions_b` in B's units, `area_b` its
/// surface area in the same units). 0 for equal maps; a map that sends an arm to the other arm
/// scores a sizeable fraction of the arm's length. Returns 0 when A has no mass or B no area.
///
/// # Panics
/// When `mass_a`, `m1` and `m2` differ in length, or an index is not below `positions_b.len()`.
pub fn disagreement(
    positions_b: &[[f64; 3]],
    area_b: f64,
    mass_a: &[f64],
    m1: &[u32],
    m2: &[u32],
) -> f64 {
    assert_eq!(mass_a.len(), m1.len(), "mass and first map");
    assert_eq!(mass_a.len(), m2.len(), "mass and second map");
    let (mut num, mut den) = (0.0, 0.0);
    for ((&x, &y), &m) in m1.iter().zip(m2).zip(mass_a) {
        let (p, q) = (positions_b[x as usize], positions_b[y as usize]);
        num += m * ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        den += m;
    }
    if den > 0.0 && area_b > 0.0 {
        num / den / area_b.sqrt()
    } else {
        0.0
    }
}

/// The index of the candidate map `A → B` whose summed [`disagreement`] with all the others is
/// least (the medoid; the first on ties), and that sum divided by the number of others (0 for a
/// single candidate).
///
/// # Panics
/// When `candidates` is empty, or as [`disagreement`].
pub fn consensus(
    candidates: &[&[u32]],
    positions_b: &[[f64; 3]],
    area_b: f64,
    mass_a: &[f64],
) -> (usize, f64) {
    assert!(!candidates.is_empty(), "no candidate maps");
    let n = candidates.len();
    let mut sums = vec![0.0; n];
    for i in 0..n {
        for j in i + 1..n {
            let d = disagreement(positions_b, area_b, mass_a, candidates[i], candidates[j]);
            sums[i] += d;
            sums[j] += d;
        }
    }
    let mut best = 0;
    for (i, s) in sums.iter().enumerate().skip(1) {
        if *s < sums[best] {
            best = i;
        }
    }
    (best, sums[best] / (n - 1).max(1) as f64)
}

/// One map of [`correspond_collection`].
#[derive(Clone, Debug)]
pub struct CollectionMap {
    /// The source shape's index in the collection.
    pub from: usize,
    /// The target shape's index.
    pub to: usize,
    /// The kept map and its report: the pair's own [`correspond`] result, or (when `via` is set)
    /// the composed map, refined when [`CollectionParams::refine_composed`] is set.
    pub kept: Correspondence,
    /// `None`: the pair's own map was kept; `Some(c)`: the route through shape `c` was.
    pub via: Option<usize>,
    /// The kept candidate's mean [`disagreement`] with the other candidates.
    pub disagreement: f64,
    /// The pair's own map (what [`correspond`] alone returns), kept for comparison.
    pub direct: Vec<u32>,
}

/// How [`correspond_collection`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollectionParams {
    /// The settings of every pair's own map (and of the refinement of a composed one).
    pub pair: CorrespondParams,
    /// Refine a kept composed map once more from its composition (ZoomOut with `pair.refine`
    /// and the cue's refinement columns), instead of keeping the composition as it is.
    pub refine_composed: bool,
}

/// Every ordered pair's own map in a collection (`own[i][j]`: [`correspond`] `shapes[i] →
/// shapes[j]`), the input of [`choose_routes`].
#[derive(Clone, Debug)]
pub struct OwnMaps {
    n: usize,
    maps: Vec<Option<Correspondence>>,
}

impl OwnMaps {
    /// Runs [`correspond`] for every ordered pair `i ≠ j` of `shapes` (`n·(n − 1)` runs;
    /// `starts[i]` are shape `i`'s descriptors).
    ///
    /// # Errors
    /// As [`correspond`]; [`MapError::Length`] when `starts` and `shapes` differ in length.
    pub fn compute(
        shapes: &[MapShape<'_>],
        starts: &[Start<'_>],
        params: &CorrespondParams,
    ) -> Result<OwnMaps, MapError> {
        let n = shapes.len();
        if starts.len() != n {
            return Err(MapError::Length {
                what: "descriptor sets of the collection",
                expected: n,
                found: starts.len(),
            });
        }
        let mut maps = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                maps.push(if i == j {
                    None
                } else {
                    Some(correspond(
                        &shapes[i], &shapes[j], starts[i], starts[j], params,
                    )?)
                });
            }
        }
        Ok(OwnMaps { n, maps })
    }

    /// The number of shapes.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the collection is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The own map `i → j` (`None` for `i = j` or an index out of range).
    pub fn get(&self, i: usize, j: usize) -> Option<&Correspondence> {
        if i < self.n && j < self.n {
            self.maps[i * self.n + j].as_ref()
        } else {
            None
        }
    }
}

/// The maps of the ordered `pairs` (indices into `shapes`, `i ≠ j`), each chosen among the
/// pair's own map in `own` and its routes through every other shape (`i → c → j`) by
/// [`consensus`]; a chosen route is refined again when `params.refine_composed` is set (one
/// [`refine_map`] run). With fewer than three shapes every pair keeps its own map.
///
/// # Errors
/// As [`refine_map`]; [`MapError::Length`] when `own` is not of `shapes`' size, or a pair is
/// out of range or has `i = j`.
pub fn choose_routes(
    shapes: &[MapShape<'_>],
    starts: &[Start<'_>],
    own: &OwnMaps,
    params: &CollectionParams,
    pairs: &[(usize, usize)],
) -> Result<Vec<CollectionMap>, MapError> {
    let n = shapes.len();
    if own.len() != n || starts.len() != n {
        return Err(MapError::Length {
            what: "own maps and descriptor sets of the collection",
            expected: n,
            found: if own.len() != n {
                own.len()
            } else {
                starts.len()
            },
        });
    }
    let map = |i: usize, j: usize| &own.get(i, j).expect("checked pair").map;
    let mut out = Vec::with_capacity(pairs.len());
    for &(i, j) in pairs {
        if i >= n || j >= n || i == j {
            return Err(MapError::Length {
                what: "pair of the collection (two different shapes)",
                expected: n,
                found: i.max(j),
            });
        }
        let routes: Vec<usize> = (0..n).filter(|&c| c != i && c != j).collect();
        let composed: Vec<Vec<u32>> = routes
            .iter()
            .map(|&c| compose(map(i, c), map(c, j)))
            .collect();
        let mut cands: Vec<&[u32]> = vec![map(i, j)];
        cands.extend(composed.iter().map(Vec::as_slice));
        let (b, score) = consensus(
            &cands,
            &shapes[j].mesh.vertices,
            shapes[j].mesh.area(),
            &shapes[i].mass,
        );
        let (kept, via) = if b == 0 {
            (own.get(i, j).expect("checked pair").clone(), None)
        } else if params.refine_composed {
            let r = refine_map(
                &shapes[i],
                &shapes[j],
                starts[i],
                starts[j],
                &params.pair,
                &composed[b - 1],
            )?;
            (r, Some(routes[b - 1]))
        } else {
            let m = composed[b - 1].clone();
            let c = Correspondence {
                orientation: super::map_orientation(shapes[i].mesh, shapes[j].mesh, &m),
                initial: m.clone(),
                map: m,
                seconds: (0.0, 0.0),
                energy: None,
                from_fmap: false,
            };
            (c, Some(routes[b - 1]))
        };
        out.push(CollectionMap {
            from: i,
            to: j,
            kept,
            via,
            disagreement: score,
            direct: map(i, j).clone(),
        });
    }
    Ok(out)
}

/// The maps between every ordered pair of `shapes` (`i ≠ j`, in row order): [`OwnMaps::compute`]
/// then [`choose_routes`] on all pairs. `starts[i]` are shape `i`'s descriptors.
///
/// # Errors
/// As [`OwnMaps::compute`] and [`choose_routes`].
pub fn correspond_collection(
    shapes: &[MapShape<'_>],
    starts: &[Start<'_>],
    params: &CollectionParams,
) -> Result<Vec<CollectionMap>, MapError> {
    let own = OwnMaps::compute(shapes, starts, &params.pair)?;
    let n = shapes.len();
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
        .collect();
    choose_routes(shapes, starts, &own, params, &pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::shapes::icosphere;

    /// The map of a centrally symmetric mesh onto itself that sends each vertex to the vertex
    /// nearest its antipode.
    fn antipodal(mesh: &Mesh) -> Vec<u32> {
        let n = mesh.vertices.len();
        (0..n)
            .map(|i| {
                let p = mesh.vertices[i];
                let d = |j: usize| {
                    let v = mesh.vertices[j];
                    (v[0] + p[0]).powi(2) + (v[1] + p[1]).powi(2) + (v[2] + p[2]).powi(2)
                };
                (0..n)
                    .min_by(|&x, &y| d(x).total_cmp(&d(y)))
                    .expect("vertices") as u32
            })
            .collect()
    }

    #[test]
    fn composing_with_the_identity_changes_nothing() {
        let ab = [2u32, 0, 1, 1];
        assert_eq!(compose(&ab, &[0, 1, 2]), ab.to_vec());
        assert_eq!(compose(&[0, 1, 2], &ab[..3]), vec![2, 0, 1]);
        // A 3-cycle composed three times is the identity.
        let cyc = [1u32, 2, 0];
        assert_eq!(compose(&compose(&cyc, &cyc), &cyc), vec![0, 1, 2]);
    }

    #[test]
    fn disagreement_is_zero_for_equal_maps_and_scales_with_the_distance() {
        // Two points at distance 3 on a "shape" of area 9: one of two equal-mass vertices sent
        // to the other point gives 0.5 · 3 / √9 = 0.5.
        let pos = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let mass = [1.0, 1.0];
        assert_eq!(disagreement(&pos, 9.0, &mass, &[0, 1], &[0, 1]), 0.0);
        assert!((disagreement(&pos, 9.0, &mass, &[0, 1], &[0, 0]) - 0.5).abs() < 1e-15);
        // Symmetric, and the mass weights the vertices.
        let heavy = [3.0, 1.0];
        let d = disagreement(&pos, 9.0, &heavy, &[1, 1], &[0, 1]);
        assert!((d - 0.75).abs() < 1e-15, "{d}");
        assert_eq!(d, disagreement(&pos, 9.0, &heavy, &[0, 1], &[1, 1]));
    }

    #[test]
    fn the_majority_outvotes_a_wrong_map() {
        // On a sphere: the identity three times and the antipodal map once, in every order of
        // the candidates; the medoid is always an identity, with a mean disagreement of a third
        // of the antipodal distance.
        let mesh = icosphere(2, 1.0);
        let n = mesh.vertices.len();
        let id: Vec<u32> = (0..n as u32).collect();
        let anti = antipodal(&mesh);
        let mass = vec![1.0; n];
        let area = mesh.area();
        let far = disagreement(&mesh.vertices, area, &mass, &id, &anti);
        assert!((far - 2.0 / area.sqrt()).abs() < 1e-9, "{far}");
        for wrong in 0..4 {
            let mut cands: Vec<&[u32]> = vec![&id; 4];
            cands[wrong] = &anti;
            let (k, score) = consensus(&cands, &mesh.vertices, area, &mass);
            assert_ne!(k, wrong);
            assert_eq!(k, usize::from(wrong == 0));
            assert!((score - far / 3.0).abs() < 1e-12, "{score}");
        }
        // One candidate: itself, with no disagreement.
        assert_eq!(consensus(&[&anti], &mesh.vertices, area, &mass), (0, 0.0));
    }

    #[test]
    fn a_wrong_own_map_is_replaced_by_the_routes_that_agree() {
        let mesh = icosphere(2, 1.0);
        let n = mesh.vertices.len();
        let c = crate::spectrum::computed(&mesh, 12);
        let shape = MapShape::new(&mesh, &c.record.values, c.record.vectors.as_ref()).unwrap();
        let id: Vec<u32> = (0..n as u32).collect();
        let anti = antipodal(&mesh);
        let report = |m: &[u32]| Correspondence {
            orientation: super::super::map_orientation(&mesh, &mesh, m),
            initial: m.to_vec(),
            map: m.to_vec(),
            seconds: (0.0, 0.0),
            energy: None,
            from_fmap: false,
        };
        // Four copies of one sphere; every own map is the identity except 0 → 3, antipodal.
        let k = 4;
        let own = OwnMaps {
            n: k,
            maps: (0..k * k)
                .map(|x| {
                    let (i, j) = (x / k, x % k);
                    (i != j).then(|| report(if (i, j) == (0, 3) { &anti } else { &id }))
                })
                .collect(),
        };
        let shapes = vec![shape; k];
        let signs = faer::Mat::<f64>::zeros(n, 4);
        let starts = vec![Start::Signs(signs.as_ref()); k];
        let params = CollectionParams {
            pair: CorrespondParams::default(),
            refine_composed: false,
        };
        let out =
            choose_routes(&shapes, &starts, &own, &params, &[(0, 3), (3, 0), (1, 2)]).unwrap();
        // 0 → 3: both routes (through 1 and 2) are the identity and outvote the own map; the
        // first of them is kept.
        assert_eq!(out[0].via, Some(1));
        assert_eq!(out[0].kept.map, id);
        assert_eq!(out[0].direct, anti);
        assert!(out[0].kept.orientation.preserved > 0.99);
        // 3 → 0 and 1 → 2 are right: their own maps stay, agreeing with every route but the
        // one through the wrong map.
        for m in &out[1..] {
            assert_eq!(m.via, None);
            assert_eq!(m.kept.map, id);
        }
        // Three shapes give one route against the own map: a tie, and the own map stays.
        let three = OwnMaps {
            n: 3,
            maps: (0..9)
                .map(|x| {
                    let (i, j) = (x / 3, x % 3);
                    (i != j).then(|| report(if (i, j) == (0, 2) { &anti } else { &id }))
                })
                .collect(),
        };
        let out = choose_routes(&shapes[..3], &starts[..3], &three, &params, &[(0, 2)]).unwrap();
        assert_eq!((out[0].via, &out[0].kept.map), (None, &anti));
        // Bad pairs are errors, not panics.
        for bad in [(0, 0), (0, 4)] {
            assert!(matches!(
                choose_routes(&shapes, &starts, &own, &params, &[bad]),
                Err(MapError::Length { .. })
            ));
        }
    }
}
