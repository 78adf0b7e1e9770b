//! Dense correspondences end to end: descriptors → initial map → spectral refinement, with or
//! without the orientation cue ([`correspond`]). The one implementation behind `lbssd
//! correspond`, the map rows of `lbssd eval`, `lbssd.correspond` in Python and the browser's
//! geometry module (`trainer/geometry/wasm`); the trainer's `evaluation::mapping` only turns its
//! codes into [`Start::Signs`].
//!
//! The map direction is `A → B` throughout: one 0-based vertex of B per vertex of A.
//!
//! 1. **Initial map**: each vertex of A to its nearest descriptor on B: Hamming distance for
//!    binary codes (as `±1` rows, [`signs_from_bytes`], so ties go to the lowest index like
//!    `lbssd match`), Euclidean for real-valued descriptors. With the orientation cue, the
//!    reflection-odd descriptors of both shapes ([`super::odd_descriptors`]) are appended,
//!    weighted by [`OrientationCue::init_weight`].
//! 2. **Refinement**: ZoomOut ([`super::zoomout()`]), by default started from the pointwise map
//!    of a functional map fitted to the descriptors and the odd descriptors ([`RefineStart`];
//!    [`RefineStart::Select`] runs several starts both ways and keeps one by a
//!    ground-truth-free score of [`super::consistency`], [`correspond_both_ways`]);
//!    with the cue, the odd descriptors are appended to every nearest-neighbour search too
//!    ([`OrientationCue::refine_weight`]).
//! 3. **Orientation check**: the share of A's triangles whose mapped triangles on B keep their
//!    orientation ([`super::map_orientation`]); a map that turns most of them over is a mirror
//!    map, reported in [`Correspondence::orientation`].

use super::consistency::{map_scores, MapScores, ScoredShape};
use super::spectral_ops::{coefficients, combine, multiplication_basis, orientation_basis, wks};
use super::{
    check_orientation, fit_descriptor_fmap, fit_fmap_with_operators, map_orientation, nearest_rows,
    odd_descriptors, pointwise_from_fmap, zoomout_with, Cue, FitInputs, FmapFit, MapOrientation,
    Neighbours, OddParams, OperatorPair, OrientationError, OrientationReport, RefineError,
    SpectralShape, ZoomOutParams,
};
use crate::clock::Stopwatch;
use crate::mesh::Mesh;
use faer::{Mat, MatRef};

/// A shape ready for correspondence: its mesh, unit-area spectrum and lumped mass.
#[derive(Clone, Debug)]
pub struct MapShape<'a> {
    /// The mesh (its own units; the faces' orientation is read for the cue).
    pub mesh: &'a Mesh,
    /// Unit-area eigenvalues, ascending.
    pub values: &'a [f64],
    /// `#V × k` M-orthonormal eigenvectors of the unit-area shape.
    pub vectors: MatRef<'a, f64>,
    /// Lumped barycentric mass of the unit-area shape, `#V`.
    pub mass: Vec<f64>,
    /// The mesh's face orientation.
    pub orientation: OrientationReport,
}

impl<'a> MapShape<'a> {
    /// Builds the mass (unit-area operators of `mesh`) and checks the orientation.
    ///
    /// # Errors
    /// [`MapError::Operators`] for a mesh the operators reject; [`MapError::Length`] when the
    /// spectrum's row count is not the vertex count.
    pub fn new(
        mesh: &'a Mesh,
        values: &'a [f64],
        vectors: MatRef<'a, f64>,
    ) -> Result<MapShape<'a>, MapError> {
        if vectors.nrows() != mesh.vertices.len() {
            return Err(MapError::Length {
                what: "eigenvector rows",
                expected: mesh.vertices.len(),
                found: vectors.nrows(),
            });
        }
        let mass = crate::operators::build(mesh)?.mass;
        Ok(MapShape {
            mesh,
            values,
            vectors,
            mass,
            orientation: check_orientation(mesh),
        })
    }

    /// The eigenvectors and mass as the refinement functions take them.
    pub fn spectral(&self) -> SpectralShape<'_> {
        SpectralShape {
            vectors: self.vectors,
            mass: &self.mass,
        }
    }
}

/// A shape's descriptors for the initial map.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// Binary codes as a `#V × r` matrix of signs ([`signs_from_bytes`]: `+1` where bit `i` is
    /// set, `−1` otherwise), so that `‖a − b‖² = 4 · Hamming distance` and Euclidean nearest
    /// neighbours are Hamming nearest neighbours.
    Signs(MatRef<'a, f64>),
    /// Real-valued descriptors, `#V × d` (Euclidean nearest neighbours).
    Real(MatRef<'a, f64>),
}

impl Start<'_> {
    /// The descriptor rows and the factor that makes their mean squared distance of order one
    /// per dimension-free unit: codes as ±1 (factor `1/√r`), real rows divided by their RMS row
    /// norm.
    fn rows(&self) -> (Mat<f64>, f64) {
        match self {
            Start::Signs(s) => (s.to_owned(), 1.0 / (s.ncols() as f64).sqrt()),
            Start::Real(m) => {
                let ms = (0..m.nrows())
                    .map(|i| (0..m.ncols()).map(|k| m[(i, k)].powi(2)).sum::<f64>())
                    .sum::<f64>()
                    / m.nrows().max(1) as f64;
                (m.to_owned(), 1.0 / ms.sqrt().max(1e-300))
            }
        }
    }
}

/// Binary codes stored as `bytes_per_code = bits / 8` little-endian bytes per vertex (the core's
/// serialised order: byte `k`, bit `j` is bit `8k + j`; what `.codes` files and the browser's
/// core module hold) as the `count × bits` sign matrix of [`Start::Signs`].
///
/// # Errors
/// [`MapError::Descriptors`] when `bits` is 0 or not a multiple of 8, or `bytes` is not `count ·
/// bits / 8` long.
///
/// ```
/// use lbssd_geometry::refine::mapping::signs_from_bytes;
/// let s = signs_from_bytes(&[0b0000_0101, 0xff], 8, 2).unwrap();
/// assert_eq!((s[(0, 0)], s[(0, 1)], s[(0, 2)], s[(1, 7)]), (1.0, -1.0, 1.0, 1.0));
/// ```
pub fn signs_from_bytes(bytes: &[u8], bits: usize, count: usize) -> Result<Mat<f64>, MapError> {
    if bits == 0 || !bits.is_multiple_of(8) {
        return Err(MapError::Descriptors(format!(
            "{bits}-bit codes: the width must be a positive multiple of 8"
        )));
    }
    let per = bits / 8;
    if count.checked_mul(per) != Some(bytes.len()) {
        return Err(MapError::Length {
            what: "code bytes",
            expected: count.saturating_mul(per),
            found: bytes.len(),
        });
    }
    Ok(Mat::from_fn(count, bits, |v, i| {
        if (bytes[v * per + i / 8] >> (i % 8)) & 1 == 1 {
            1.0
        } else {
            -1.0
        }
    }))
}

/// The orientation cue: reflection-odd descriptors in the initial map and in the refinement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationCue {
    /// How the odd descriptors are made.
    pub odd: OddParams,
    /// Their weight in the initial map, against descriptor rows normalised to unit RMS norm
    /// (0: not used there).
    pub init_weight: f64,
    /// Their weight in the refinement's searches, against spectral rows of squared norm about
    /// `k` (0: not used there).
    pub refine_weight: f64,
}

impl Default for OrientationCue {
    fn default() -> Self {
        OrientationCue {
            odd: OddParams::default(),
            init_weight: 1.0,
            refine_weight: 2.0,
        }
    }
}

/// A functional-map start for the refinement: `C` fitted from the descriptors
/// ([`fit_descriptor_fmap`]) with the descriptors' columns (total weight 1) and, with the cue,
/// the reflection-odd columns (total weight [`FmapStart::odd_weight`]); the pointwise map it
/// induces (with the cue columns as in the refinement) starts ZoomOut. With
/// [`FmapStart::orient_weight`] or [`FmapStart::dcomm_weight`] above 0 the fit adds
/// operator-commutativity terms and solves them jointly ([`fit_fmap_with_operators`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FmapStart {
    /// The fit's basis size and Laplacian weight.
    pub fit: FmapFit,
    /// Total weight of the reflection-odd columns against the descriptors' (each group's
    /// squared weights sum to its weight squared; ignored without the cue).
    pub odd_weight: f64,
    /// Total weight of the orientation-preserving term of Ren et al. 2018: for every fitted
    /// column `g` (smoothed onto the fit's `k` eigenfunctions), the orientation operator `f ↦
    /// ⟨n × ∇g, ∇f⟩` of both shapes ([`super::spectral_ops::orientation_basis`]) enters as
    /// `w² ‖C O^B_g − O^A_g C‖² / ‖O^A_g‖²` with `w` the column's share of this weight (its
    /// descriptor weight over the root of the sum of their squares). 0: no such term. Needs
    /// consistently oriented faces (the cue's check); ignored without the cue.
    pub orient_weight: f64,
    /// Total weight of the descriptor-commutativity term (the multiplication operators `f ↦ g
    /// f` of the same columns, [`super::spectral_ops::multiplication_basis`], shared out as
    /// [`FmapStart::orient_weight`]). 0: no such term.
    pub dcomm_weight: f64,
    /// Total weight of real-valued wave kernel signatures ([`wks`], [`FIT_WKS_ENERGIES`]
    /// energies over every eigenpair of the spectrum) appended to the fitted columns, against
    /// the descriptors' total weight 1. 0: none. They enter the fit (and its operator terms)
    /// only, not the initial map or the refinement's searches.
    pub wks_weight: f64,
}

/// The default [`FmapStart::orient_weight`] (what `lbssd correspond --orient-weight` defaults to):
/// 0.3, adopted on the 2-fold SCAPE validation split on 2026-12-23 (before: 0).
pub const DEFAULT_ORIENT_WEIGHT: f64 = 0.3;

/// The number of wave kernel signature energies [`FmapStart::wks_weight`] adds (pyFM's
/// pipeline fits 100 WKS energies subsampled by 2).
pub const FIT_WKS_ENERGIES: usize = 50;

impl Default for FmapStart {
    /// `k` 50 (at most the refinement's `k_end`), Laplacian weight 0.1, odd weight 1,
    /// orientation-operator weight 0.3, no descriptor commutativity, no WKS columns: chosen on
    /// the 2-fold SCAPE validation split (`docs/correspondence.md`, "Robust refinement" and
    /// "Operator terms and WKS columns in the fit"). [`DEFAULT_ORIENT_WEIGHT`] is the one place
    /// of the orientation weight's default.
    fn default() -> Self {
        FmapStart {
            fit: FmapFit {
                k: 50,
                laplacian: 0.1,
            },
            odd_weight: 1.0,
            orient_weight: DEFAULT_ORIENT_WEIGHT,
            dcomm_weight: 0.0,
            wks_weight: 0.0,
        }
    }
}

/// Where the refinement starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RefineStart {
    /// From the initial pointwise map (nearest descriptors).
    Pointwise,
    /// From the pointwise map of a functional map fitted to the descriptors.
    Fmap(FmapStart),
    /// Both; the refined map with the lower [`super::Refined::energy`] is kept (an intrinsic
    /// criterion: no ground truth).
    Best(FmapStart),
    /// Several starts, each refined in both directions (`A → B` and `B → A`), the `A → B` map of
    /// the start with the best ground-truth-free score kept ([`SelectStarts`]; costs two ZoomOut
    /// runs per candidate start).
    Select(SelectStarts),
}

/// What [`RefineStart::Select`] compares its candidate starts by (all without ground truth;
/// [`super::consistency`]). Lower [`Candidate::score`] wins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SelectCriterion {
    /// The cycle error of the two directions' maps ([`MapScores::cycle`]).
    Cycle,
    /// The coverage of each shape by the other's map ([`MapScores::coverage`], higher wins).
    Coverage,
    /// The unprojected functional maps' deviation from orthogonality
    /// ([`MapScores::orthogonality`]).
    Orthogonality,
    /// The mean of both directions' final ZoomOut energies ([`super::Refined::energy`]).
    Energy,
}

/// One functional-map candidate of [`SelectStarts`]: the basis size and the
/// orientation-operator weight that replace [`SelectStarts::fmap`]'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectFit {
    /// The fit's basis size (0: no candidate).
    pub k: usize,
    /// The orientation-operator weight ([`FmapStart::orient_weight`]).
    pub orient_weight: f64,
}

/// The candidates and the criterion of [`RefineStart::Select`]: functional-map starts that
/// differ from [`SelectStarts::fmap`] only in the basis size and the orientation-operator weight
/// (one per entry of [`SelectStarts::fits`] with `k` > 0), optionally the pointwise start; each
/// runs `A → B` and `B → A`, so `n` candidates cost `2n` ZoomOut runs (and `2n` fits) instead
/// of one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectStarts {
    /// The functional-map start the candidates vary (Laplacian weight, odd weight, other terms).
    pub fmap: FmapStart,
    /// The candidates' basis sizes and orientation weights, in order; ties go to the earlier.
    pub fits: [SelectFit; 3],
    /// Whether the pointwise start (the nearest-code map) is a candidate too (after the
    /// functional-map starts).
    pub pointwise: bool,
    /// How the candidates are compared.
    pub criterion: SelectCriterion,
}

impl Default for SelectStarts {
    /// Two candidates compared by [`SelectCriterion::Cycle`]: [`FmapStart::default`] and the
    /// same without the orientation-operator term (`k` 50, weights
    /// [`DEFAULT_ORIENT_WEIGHT`] and 0), no pointwise start (4 ZoomOut runs per map; the
    /// candidate of `docs/correspondence.md`, "Several starts and a ground-truth-free choice").
    fn default() -> Self {
        let f = FmapStart::default();
        SelectStarts {
            fmap: f,
            fits: [
                SelectFit {
                    k: f.fit.k,
                    orient_weight: f.orient_weight,
                },
                SelectFit {
                    k: f.fit.k,
                    orient_weight: 0.0,
                },
                SelectFit {
                    k: 0,
                    orient_weight: 0.0,
                },
            ],
            pointwise: false,
            criterion: SelectCriterion::Cycle,
        }
    }
}

impl SelectStarts {
    /// The candidate starts in order (`None`: the pointwise start), as
    /// [`correspond_both_ways`] takes them.
    pub fn starts(&self) -> Vec<Option<FmapStart>> {
        let mut out: Vec<Option<FmapStart>> = self
            .fits
            .iter()
            .filter(|c| c.k > 0)
            .map(|c| {
                Some(FmapStart {
                    fit: FmapFit {
                        k: c.k,
                        ..self.fmap.fit
                    },
                    orient_weight: c.orient_weight,
                    ..self.fmap
                })
            })
            .collect();
        if self.pointwise {
            out.push(None);
        }
        out
    }
}

impl Default for RefineStart {
    /// [`RefineStart::Fmap`] with [`FmapStart::default`] (chosen on validation splits,
    /// `docs/correspondence.md`; [`RefineStart::Pointwise`] is the earlier behaviour).
    fn default() -> Self {
        RefineStart::Fmap(FmapStart::default())
    }
}

impl RefineStart {
    /// The names `lbssd correspond --start` takes.
    pub const NAMES: [&'static str; 4] = ["pointwise", "fmap", "best", "select"];

    /// This start with [`FmapStart::orient_weight`] set to `weight` (unchanged for
    /// [`RefineStart::Pointwise`], which fits no functional map; for [`RefineStart::Select`],
    /// every candidate with a non-zero weight gets `weight`, those without the term keep 0).
    pub fn with_orient_weight(self, weight: f64) -> RefineStart {
        match self {
            RefineStart::Pointwise => RefineStart::Pointwise,
            RefineStart::Fmap(f) => RefineStart::Fmap(FmapStart {
                orient_weight: weight,
                ..f
            }),
            RefineStart::Best(f) => RefineStart::Best(FmapStart {
                orient_weight: weight,
                ..f
            }),
            RefineStart::Select(s) => {
                let mut fits = s.fits;
                for c in fits.iter_mut().filter(|c| c.orient_weight > 0.0) {
                    c.orient_weight = weight;
                }
                RefineStart::Select(SelectStarts {
                    fmap: FmapStart {
                        orient_weight: weight,
                        ..s.fmap
                    },
                    fits,
                    ..s
                })
            }
        }
    }

    /// The functional-map settings this start fits with (for [`RefineStart::Select`], those
    /// its candidates vary); `None` for [`RefineStart::Pointwise`].
    pub fn fmap(&self) -> Option<FmapStart> {
        match self {
            RefineStart::Pointwise => None,
            RefineStart::Fmap(f) | RefineStart::Best(f) => Some(*f),
            RefineStart::Select(s) => Some(s.fmap),
        }
    }

    /// `"pointwise"`, `"fmap"`, `"best"` (both with [`FmapStart::default`]) or `"select"`
    /// ([`SelectStarts::default`]); `None` for any other name.
    pub fn from_name(name: &str) -> Option<RefineStart> {
        match name {
            "pointwise" => Some(RefineStart::Pointwise),
            "fmap" => Some(RefineStart::Fmap(FmapStart::default())),
            "best" => Some(RefineStart::Best(FmapStart::default())),
            "select" => Some(RefineStart::Select(SelectStarts::default())),
            _ => None,
        }
    }
}

/// How [`correspond`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrespondParams {
    /// The refinement's schedule; `None`: the raw initial map.
    pub refine: Option<ZoomOutParams>,
    /// The orientation cue; `None`: intrinsic only (a mirror map is then as good as the right
    /// one).
    pub cue: Option<OrientationCue>,
    /// Where the refinement starts (ignored without refinement).
    pub start: RefineStart,
}

impl Default for CorrespondParams {
    /// Refinement with [`ZoomOutParams::default`] from [`RefineStart::default`] and the
    /// orientation cue with [`OrientationCue::default`] (what `lbssd correspond` runs without
    /// options).
    fn default() -> Self {
        CorrespondParams {
            refine: Some(ZoomOutParams::default()),
            cue: Some(OrientationCue::default()),
            start: RefineStart::default(),
        }
    }
}

impl CorrespondParams {
    /// The eigenpairs each shape's spectrum needs for these settings with a model of
    /// `model_eigenpairs`: `max(k_end, model_eigenpairs)` with refinement (`lbssd correspond`
    /// computes this many), `model_eigenpairs` without.
    pub fn eigenpairs(&self, model_eigenpairs: usize) -> usize {
        self.refine
            .map_or(model_eigenpairs, |z| z.k_end.max(model_eigenpairs))
    }
}

/// What [`correspond`] returns.
#[derive(Clone, Debug)]
pub struct Correspondence {
    /// The map `A → B`: one vertex of B per vertex of A.
    pub map: Vec<u32>,
    /// The initial map (before refinement).
    pub initial: Vec<u32>,
    /// How the final map treats the meshes' orientation.
    pub orientation: MapOrientation,
    /// Seconds spent: initial map (odd descriptors included), refinement (both 0 on
    /// `wasm32-unknown-unknown`, which has no clock).
    pub seconds: (f64, f64),
    /// The refinement's final [`super::Refined::energy`] (`None` for a raw map).
    pub energy: Option<f64>,
    /// Whether the kept refinement started from the fitted functional map.
    pub from_fmap: bool,
}

/// Why [`correspond`] failed.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A shape's operators could not be built.
    #[error(transparent)]
    Operators(#[from] crate::operators::OperatorError),
    /// The refinement rejected its inputs.
    #[error(transparent)]
    Refine(#[from] RefineError),
    /// The orientation cue needs consistently oriented faces.
    #[error("shape {shape}: {source}")]
    Orientation {
        /// `A` or `B`.
        shape: &'static str,
        /// What is wrong.
        source: OrientationError,
    },
    /// Inputs of different sizes.
    #[error("{what}: expected {expected}, found {found}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Expected.
        expected: usize,
        /// Found.
        found: usize,
    },
    /// The two shapes' descriptors are of different kinds or widths.
    #[error("descriptors differ: {0}")]
    Descriptors(String),
}

/// Appends `weight · cols / √c` to `rows` (`n × d` → `n × (d + c)`).
fn append(rows: &Mat<f64>, cols: Option<&Mat<f64>>, weight: f64) -> Mat<f64> {
    let Some(cols) = cols else {
        return rows.clone();
    };
    let (d, c) = (rows.ncols(), cols.ncols());
    let w = weight / (c.max(1) as f64).sqrt();
    Mat::from_fn(rows.nrows(), d + c, |i, k| {
        if k < d {
            rows[(i, k)]
        } else {
            w * cols[(i, k - d)]
        }
    })
}

/// The checked inputs of a correspondence: both shapes' descriptor rows, the odd descriptors
/// (with the cue) and the rows of the initial map's search.
struct Prepared {
    fa: Mat<f64>,
    fb: Mat<f64>,
    odd: Option<(Mat<f64>, Mat<f64>, OrientationCue)>,
    qa: Mat<f64>,
    qb: Mat<f64>,
}

impl Prepared {
    /// The odd descriptors of A and B in this direction (`swap`: B's first).
    fn odd(&self, swap: bool) -> Option<(&Mat<f64>, &Mat<f64>, &OrientationCue)> {
        self.odd
            .as_ref()
            .map(|(oa, ob, c)| if swap { (ob, oa, c) } else { (oa, ob, c) })
    }
}

/// Checks the inputs of [`correspond`] and builds the descriptor rows and the odd descriptors.
fn prepare(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start_a: Start<'_>,
    start_b: Start<'_>,
    params: &CorrespondParams,
) -> Result<Prepared, MapError> {
    let (fa, scale) = start_a.rows();
    let (fb, _) = start_b.rows();
    match (start_a, start_b) {
        (Start::Signs(x), Start::Signs(y)) if x.ncols() != y.ncols() => {
            return Err(MapError::Descriptors(format!(
                "{}-bit codes on A, {}-bit on B",
                x.ncols(),
                y.ncols()
            )))
        }
        (Start::Signs(_), Start::Real(_)) | (Start::Real(_), Start::Signs(_)) => {
            return Err(MapError::Descriptors(
                "binary codes against real values".into(),
            ))
        }
        _ => {}
    }
    if fa.ncols() != fb.ncols() {
        return Err(MapError::Descriptors(format!(
            "{} dimensions on A, {} on B",
            fa.ncols(),
            fb.ncols()
        )));
    }
    for (shape, s, f) in [("A", a, &fa), ("B", b, &fb)] {
        if f.nrows() != s.mesh.vertices.len() {
            return Err(MapError::Length {
                what: if shape == "A" {
                    "descriptors of A"
                } else {
                    "descriptors of B"
                },
                expected: s.mesh.vertices.len(),
                found: f.nrows(),
            });
        }
    }
    let odd = match params.cue {
        Some(cue) => {
            for (shape, s) in [("A", a), ("B", b)] {
                s.orientation
                    .require_consistent()
                    .map_err(|source| MapError::Orientation { shape, source })?;
            }
            let make = |s: &MapShape<'_>| {
                odd_descriptors(s.mesh, s.values, s.spectral(), &s.orientation, &cue.odd)
            };
            let (oa, ob) = crate::par::join(|| make(a), || make(b));
            Some((oa, ob, cue))
        }
        None => None,
    };
    let init_weight = odd.as_ref().map_or(0.0, |(_, _, c)| c.init_weight) / scale;
    let use_init = odd.as_ref().is_some_and(|(_, _, c)| c.init_weight > 0.0);
    let qa = append(
        &fa,
        odd.as_ref().filter(|_| use_init).map(|(oa, _, _)| oa),
        init_weight,
    );
    let qb = append(
        &fb,
        odd.as_ref().filter(|_| use_init).map(|(_, ob, _)| ob),
        init_weight,
    );
    Ok(Prepared {
        fa,
        fb,
        odd,
        qa,
        qb,
    })
}

/// The refinement's cue columns in one direction.
fn refine_cue<'m>(odd: Option<(&'m Mat<f64>, &'m Mat<f64>, &OrientationCue)>) -> Option<Cue<'m>> {
    odd.filter(|(_, _, c)| c.refine_weight > 0.0)
        .map(|(oa, ob, c)| Cue {
            a: oa.as_ref(),
            b: ob.as_ref(),
            weight: c.refine_weight / (oa.ncols().max(1) as f64).sqrt(),
        })
}

/// ZoomOut `A → B` from the pointwise map `initial` (`fmap` = `None`) or from the pointwise map
/// of the functional map fitted as `fmap` says (`fa`, `fb`: the descriptor rows; `odd`: the odd
/// descriptors and the cue, in this direction).
#[allow(clippy::too_many_arguments)]
fn refine_from(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    fa: &Mat<f64>,
    fb: &Mat<f64>,
    odd: Option<(&Mat<f64>, &Mat<f64>, &OrientationCue)>,
    initial: &[u32],
    zo: &ZoomOutParams,
    fmap: Option<&FmapStart>,
) -> Result<super::Refined, MapError> {
    let cue = refine_cue(odd);
    let Some(f) = fmap else {
        return refine_zoomout(a, b, initial, zo, cue);
    };
    for (what, w) in [
        ("orientation-operator", f.orient_weight),
        ("descriptor-commutativity", f.dcomm_weight),
        ("WKS", f.wks_weight),
        ("odd-column", f.odd_weight),
    ] {
        if !w.is_finite() || w < 0.0 {
            return Err(RefineError::Schedule(format!(
                "functional-map start: {what} weight {w}: must be finite and ≥ 0"
            ))
            .into());
        }
    }
    let mut groups = vec![(fa, fb, 1.0)];
    if let Some((oa, ob, _)) = odd {
        groups.push((oa, ob, f.odd_weight));
    }
    let wks_cols = (f.wks_weight > 0.0).then(|| {
        let make = |s: &MapShape<'_>| wks(s.values, s.vectors, FIT_WKS_ENERGIES);
        crate::par::join(|| make(a), || make(b))
    });
    if let Some((wa, wb)) = wks_cols.as_ref() {
        groups.push((wa, wb, f.wks_weight));
    }
    let (da, db, w) = fit_columns(&groups);
    let fit = FmapFit {
        // No larger than the refinement's largest basis.
        k: f.fit.k.min(zo.k_end),
        ..f.fit
    };
    let inputs = FitInputs {
        a: a.spectral(),
        b: b.spectral(),
        values_a: a.values,
        values_b: b.values,
        desc_a: da.as_ref(),
        desc_b: db.as_ref(),
        weights: &w,
    };
    let orient = if odd.is_some() { f.orient_weight } else { 0.0 };
    let c = if orient > 0.0 || f.dcomm_weight > 0.0 {
        let ops = operator_terms(a, b, &inputs, fit.k, orient, f.dcomm_weight)?;
        let pairs: Vec<OperatorPair<'_>> = ops
            .iter()
            .map(|(oa, ob, weight)| OperatorPair {
                a: oa.as_ref(),
                b: ob.as_ref(),
                weight: *weight,
            })
            .collect();
        fit_fmap_with_operators(&inputs, &pairs, &fit)?
    } else {
        fit_descriptor_fmap(
            a.spectral(),
            b.spectral(),
            a.values,
            b.values,
            da.as_ref(),
            db.as_ref(),
            &w,
            &fit,
        )?
    };
    let start = pointwise_from_fmap(a.spectral(), b.spectral(), c.as_ref(), cue)?;
    refine_zoomout(a, b, &start, zo, cue)
}

/// [`zoomout_with`] `A → B`, with B's adjacency when `zo` asks for the local search.
fn refine_zoomout(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start: &[u32],
    zo: &ZoomOutParams,
    cue: Option<Cue<'_>>,
) -> Result<super::Refined, MapError> {
    let neighbours = if zo.local_from > 0 {
        Some(Neighbours::from_faces(
            b.mesh.vertices.len(),
            &b.mesh.faces,
        )?)
    } else {
        None
    };
    Ok(zoomout_with(
        a.spectral(),
        b.spectral(),
        start,
        zo,
        cue,
        neighbours.as_ref(),
    )?)
}

/// One refinement start run in both directions, with its ground-truth-free scores (what
/// [`RefineStart::Select`] compares; [`correspond_both_ways`] returns them).
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The start: `None` the pointwise start, otherwise the functional-map start's settings.
    pub fmap: Option<FmapStart>,
    /// The refined map `A → B`.
    pub ab: super::Refined,
    /// The refined map `B → A` (the same start built from B's side).
    pub ba: super::Refined,
    /// Cycle consistency, coverage and orthogonality of the two maps.
    pub scores: MapScores,
}

impl Candidate {
    /// This candidate's value of `criterion` (lower is better): the cycle error, one minus the
    /// coverage, the orthogonality defect, or the mean of both directions' final energies.
    pub fn score(&self, criterion: SelectCriterion) -> f64 {
        match criterion {
            SelectCriterion::Cycle => self.scores.cycle,
            SelectCriterion::Coverage => 1.0 - self.scores.coverage,
            SelectCriterion::Orthogonality => self.scores.orthogonality,
            SelectCriterion::Energy => 0.5 * (self.ab.energy + self.ba.energy),
        }
    }
}

/// Runs every start of `starts` (`None`: the pointwise start; `Some`: a functional-map start)
/// in both directions, `A → B` and `B → A`, and scores each pair of maps ([`map_scores`] at the
/// refinement's `k_end`). Costs two ZoomOut runs (and two fits) per start. `params.refine` must
/// be set; `params.start` is ignored.
///
/// # Errors
/// As [`correspond`]; [`MapError::Refine`] when `params.refine` is `None`.
pub fn correspond_both_ways(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start_a: Start<'_>,
    start_b: Start<'_>,
    params: &CorrespondParams,
    starts: &[Option<FmapStart>],
) -> Result<Vec<Candidate>, MapError> {
    let p = prepare(a, b, start_a, start_b, params)?;
    let zo = params
        .refine
        .ok_or_else(|| RefineError::Schedule("candidate starts need a refinement".into()))?;
    candidates(a, b, &p, &zo, starts, None)
}

/// [`correspond_both_ways`] on prepared inputs (`initial`: the initial map `A → B` when already
/// computed).
fn candidates(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    p: &Prepared,
    zo: &ZoomOutParams,
    starts: &[Option<FmapStart>],
    initial: Option<&[u32]>,
) -> Result<Vec<Candidate>, MapError> {
    let pointwise = starts.iter().any(Option::is_none);
    let init_ab = match (initial, pointwise) {
        (Some(m), _) => m.to_vec(),
        (None, true) => nearest_rows(p.qa.as_ref(), p.qb.as_ref()),
        (None, false) => Vec::new(),
    };
    let init_ba = if pointwise {
        nearest_rows(p.qb.as_ref(), p.qa.as_ref())
    } else {
        Vec::new()
    };
    fn scored<'s>(s: &'s MapShape<'_>) -> ScoredShape<'s> {
        ScoredShape {
            positions: &s.mesh.vertices,
            area: s.mesh.area(),
            spectral: s.spectral(),
        }
    }
    starts
        .iter()
        .map(|start| {
            let ab = refine_from(
                a,
                b,
                &p.fa,
                &p.fb,
                p.odd(false),
                &init_ab,
                zo,
                start.as_ref(),
            )?;
            let ba = refine_from(
                b,
                a,
                &p.fb,
                &p.fa,
                p.odd(true),
                &init_ba,
                zo,
                start.as_ref(),
            )?;
            let scores = map_scores(scored(a), scored(b), &ab.map, &ba.map, zo.k_end);
            Ok(Candidate {
                fmap: *start,
                ab,
                ba,
                scores,
            })
        })
        .collect()
}

/// The correspondence `A → B` from descriptors `start_a`, `start_b` (see the [module
/// docs](self)).
///
/// # Errors
/// [`MapError::Orientation`] when the cue is on and a mesh is not consistently oriented;
/// [`MapError::Descriptors`] / [`MapError::Length`] for mismatched inputs; [`MapError::Refine`]
/// (too few eigenpairs for the schedule, interrupted).
pub fn correspond(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start_a: Start<'_>,
    start_b: Start<'_>,
    params: &CorrespondParams,
) -> Result<Correspondence, MapError> {
    let t = Stopwatch::start();
    let p = prepare(a, b, start_a, start_b, params)?;
    let initial = nearest_rows(p.qa.as_ref(), p.qb.as_ref());
    let init_seconds = t.seconds();
    let t = Stopwatch::start();
    let (map, energy, from_fmap) = match params.refine {
        Some(zo) => {
            let run = |f: Option<&FmapStart>| {
                refine_from(a, b, &p.fa, &p.fb, p.odd(false), &initial, &zo, f)
            };
            match params.start {
                RefineStart::Pointwise => {
                    let r = run(None)?;
                    (r.map, Some(r.energy), false)
                }
                RefineStart::Fmap(f) => {
                    let r = run(Some(&f))?;
                    (r.map, Some(r.energy), true)
                }
                RefineStart::Best(f) => {
                    let (pt, q) = (run(None)?, run(Some(&f))?);
                    if q.energy < pt.energy {
                        (q.map, Some(q.energy), true)
                    } else {
                        (pt.map, Some(pt.energy), false)
                    }
                }
                RefineStart::Select(s) => {
                    let starts = s.starts();
                    let mut all = candidates(a, b, &p, &zo, &starts, Some(&initial))?;
                    let c = all.swap_remove(pick(&all, s.criterion));
                    (c.ab.map, Some(c.ab.energy), c.fmap.is_some())
                }
            }
        }
        None => (initial.clone(), None, false),
    };
    let refine_seconds = t.seconds();
    Ok(Correspondence {
        orientation: map_orientation(a.mesh, b.mesh, &map),
        map,
        initial,
        seconds: (init_seconds, refine_seconds),
        energy,
        from_fmap,
    })
}

/// Refines a given map `initial: A → B` with the settings of `params` as [`correspond`] refines
/// its pointwise start (ZoomOut with `params.refine`, the cue's refinement columns when
/// `params.cue` is set; `params.start` is ignored). The report's `initial` is `initial`. Used to
/// polish a map composed through a third shape ([`super::collection`]).
///
/// # Errors
/// As [`correspond`]; [`MapError::Length`] when `initial` is not one index per vertex of A;
/// [`MapError::Refine`] when `params.refine` is `None` or an index of `initial` is out of range.
pub fn refine_map(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start_a: Start<'_>,
    start_b: Start<'_>,
    params: &CorrespondParams,
    initial: &[u32],
) -> Result<Correspondence, MapError> {
    if initial.len() != a.mesh.vertices.len() {
        return Err(MapError::Length {
            what: "initial map",
            expected: a.mesh.vertices.len(),
            found: initial.len(),
        });
    }
    let zo = params
        .refine
        .ok_or_else(|| RefineError::Schedule("refining a map needs a schedule".into()))?;
    let t = Stopwatch::start();
    let p = prepare(a, b, start_a, start_b, params)?;
    let r = refine_from(a, b, &p.fa, &p.fb, p.odd(false), initial, &zo, None)?;
    Ok(Correspondence {
        orientation: map_orientation(a.mesh, b.mesh, &r.map),
        map: r.map,
        initial: initial.to_vec(),
        seconds: (0.0, t.seconds()),
        energy: Some(r.energy),
        from_fmap: false,
    })
}

/// The index of the candidate with the lowest [`Candidate::score`] (the first on ties).
///
/// # Panics
/// When `all` is empty.
pub fn pick(all: &[Candidate], criterion: SelectCriterion) -> usize {
    assert!(!all.is_empty(), "no candidates");
    let mut best = 0;
    for (i, c) in all.iter().enumerate().skip(1) {
        if c.score(criterion) < all[best].score(criterion) {
            best = i;
        }
    }
    best
}

/// One operator term with owned matrices: A's operator, B's, its weight.
type OwnedPair = (Mat<f64>, Mat<f64>, f64);

/// The operator terms of a functional-map fit with operators: for every fitted column `g` of
/// `inputs` with a non-zero weight, its orientation operators (weight `orient · w_g / ‖w‖`) and/or
/// its multiplication operators (weight `dcomm · w_g / ‖w‖`) on A and B, built from the column's
/// projection onto the first `k` eigenfunctions. The shapes' orientation must have been checked.
fn operator_terms(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    inputs: &FitInputs<'_>,
    k: usize,
    orient: f64,
    dcomm: f64,
) -> Result<Vec<OwnedPair>, RefineError> {
    let norm = inputs.weights.iter().map(|w| w * w).sum::<f64>().sqrt();
    if norm == 0.0 {
        return Ok(Vec::new());
    }
    let ca = coefficients(a.spectral(), inputs.desc_a, k);
    let cb = coefficients(b.spectral(), inputs.desc_b, k);
    let mut out = Vec::new();
    for (total, orientation) in [(orient, true), (dcomm, false)] {
        if total <= 0.0 {
            continue;
        }
        let basis = |s: &MapShape<'_>| {
            if orientation {
                orientation_basis(s.mesh, s.spectral(), &s.orientation, k)
            } else {
                multiplication_basis(s.spectral(), k)
            }
        };
        let (ba, bb) = crate::par::join(|| basis(a), || basis(b));
        let (ba, bb) = (ba?, bb?);
        for (g, &w) in inputs.weights.iter().enumerate() {
            if w > 0.0 {
                let col = |c: &Mat<f64>| (0..k).map(|i| c[(i, g)]).collect::<Vec<_>>();
                out.push((
                    combine(&ba, &col(&ca)),
                    combine(&bb, &col(&cb)),
                    total * w / norm,
                ));
            }
        }
    }
    Ok(out)
}

/// The descriptor columns of a functional-map fit and their weights: the groups' columns side by
/// side, each column of a group of `c` columns and total weight `w` weighted `w/√c` (the
/// descriptors first, with total weight 1).
fn fit_columns(groups: &[(&Mat<f64>, &Mat<f64>, f64)]) -> (Mat<f64>, Mat<f64>, Vec<f64>) {
    let d: usize = groups.iter().map(|(x, _, _)| x.ncols()).sum();
    let mut w = Vec::with_capacity(d);
    for (x, _, total) in groups {
        w.extend(std::iter::repeat_n(
            total / (x.ncols().max(1) as f64).sqrt(),
            x.ncols(),
        ));
    }
    let join = |side: usize| {
        let n = groups
            .first()
            .map_or(0, |g| if side == 0 { g.0 } else { g.1 }.nrows());
        let mut out = Mat::<f64>::zeros(n, d);
        let mut at = 0;
        for g in groups {
            let x = if side == 0 { g.0 } else { g.1 };
            out.as_mut()
                .subcols_mut(at, x.ncols())
                .copy_from(x.as_ref());
            at += x.ncols();
        }
        out
    };
    (join(0), join(1), w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    /// `mesh` and its first 40 eigenpairs: the shapes the self-map tests map onto themselves.
    fn with_40_pairs(mesh: crate::mesh::Mesh) -> (crate::mesh::Mesh, crate::spectrum::Computed) {
        let c = crate::spectrum::computed(&mesh, 40);
        (mesh, c)
    }

    /// A bumpy sphere (no symmetry) with 40 eigenpairs (descriptors: eigenvectors 1–8).
    fn bumpy_fixture() -> (crate::mesh::Mesh, crate::spectrum::Computed) {
        with_40_pairs(crate::shapes::bumpy::bumpy_sphere(3))
    }

    #[test]
    fn signs_follow_the_core_bit_order_and_reject_bad_lengths() {
        // Vertex 0: bit 0 and bit 9 set; vertex 1: every bit.
        let s = signs_from_bytes(&[0x01, 0x02, 0xff, 0xff], 16, 2).unwrap();
        let set: Vec<usize> = (0..16).filter(|&i| s[(0, i)] > 0.0).collect();
        assert_eq!(set, vec![0, 9]);
        assert!((0..16).all(|i| s[(1, i)] == 1.0));
        // Squared distance = 4 · Hamming distance (14 bits differ).
        let d2: f64 = (0..16).map(|i| (s[(0, i)] - s[(1, i)]).powi(2)).sum();
        assert_eq!(d2, 4.0 * 14.0);
        assert!(matches!(
            signs_from_bytes(&[0; 3], 16, 2),
            Err(MapError::Length {
                expected: 4,
                found: 3,
                ..
            })
        ));
        assert!(matches!(
            signs_from_bytes(&[0; 3], 12, 2),
            Err(MapError::Descriptors(_))
        ));
    }

    #[test]
    fn the_operator_terms_and_wks_columns_keep_a_shape_mapped_to_itself() {
        let (mesh, c) = bumpy_fixture();
        let shape = MapShape::new(&mesh, &c.record.values, c.record.vectors.as_ref()).unwrap();
        let d = c.record.vectors.subcols(1, 8);
        let zo = ZoomOutParams {
            k_start: 5,
            k_end: 30,
            samples: 0,
            ..Default::default()
        };
        for (orient, dcomm, wks) in [(1.0, 0.0, 0.0), (0.0, 1.0, 1.0), (1.0, 1.0, 1.0)] {
            let start = FmapStart {
                fit: FmapFit {
                    k: 20,
                    laplacian: 0.1,
                },
                orient_weight: orient,
                dcomm_weight: dcomm,
                wks_weight: wks,
                ..FmapStart::default()
            };
            let params = CorrespondParams {
                refine: Some(zo),
                cue: Some(OrientationCue::default()),
                start: RefineStart::Fmap(start),
            };
            let r = correspond(&shape, &shape, Start::Real(d), Start::Real(d), &params).unwrap();
            let exact = r.map.iter().enumerate().filter(|(i, &j)| *i == j as usize);
            assert_eq!(exact.count(), r.map.len(), "{orient} {dcomm} {wks}");
            assert!(r.from_fmap && !r.orientation.is_mirrored());
        }
        // A negative weight is refused, not ignored.
        let params = CorrespondParams {
            refine: Some(zo),
            cue: Some(OrientationCue::default()),
            start: RefineStart::default().with_orient_weight(-1.0),
        };
        let e = correspond(&shape, &shape, Start::Real(d), Start::Real(d), &params).unwrap_err();
        assert!(
            e.to_string().contains("orientation-operator weight -1"),
            "{e}"
        );
        assert_eq!(
            RefineStart::Pointwise.with_orient_weight(2.0),
            RefineStart::Pointwise
        );
    }

    #[test]
    fn select_runs_every_candidate_both_ways_and_keeps_a_self_map_exact() {
        let (mesh, c) = bumpy_fixture();
        let shape = MapShape::new(&mesh, &c.record.values, c.record.vectors.as_ref()).unwrap();
        let d = c.record.vectors.subcols(1, 8);
        let select = SelectStarts {
            fmap: FmapStart {
                fit: FmapFit {
                    k: 20,
                    laplacian: 0.1,
                },
                ..FmapStart::default()
            },
            fits: [
                SelectFit {
                    k: 20,
                    orient_weight: 0.3,
                },
                SelectFit {
                    k: 10,
                    orient_weight: 0.0,
                },
                SelectFit {
                    k: 0,
                    orient_weight: 0.0,
                },
            ],
            pointwise: true,
            criterion: SelectCriterion::Cycle,
        };
        let starts = select.starts();
        assert_eq!(starts.len(), 3);
        assert_eq!(
            starts[1].map(|f| (f.fit.k, f.orient_weight)),
            Some((10, 0.0))
        );
        assert!(starts[2].is_none());
        let params = CorrespondParams {
            refine: Some(ZoomOutParams {
                k_start: 5,
                k_end: 30,
                samples: 0,
                ..Default::default()
            }),
            cue: Some(OrientationCue::default()),
            start: RefineStart::Select(select),
        };
        let all = correspond_both_ways(
            &shape,
            &shape,
            Start::Real(d),
            Start::Real(d),
            &params,
            &starts,
        )
        .unwrap();
        assert_eq!(all.len(), 3);
        for cand in &all {
            // The identity both ways: cycle error 0, every vertex covered.
            assert_eq!(cand.scores.cycle, 0.0, "{:?}", cand.fmap);
            assert!((cand.scores.coverage - 1.0).abs() < 1e-12);
            assert_eq!(cand.ab.map, cand.ba.map);
        }
        let r = correspond(&shape, &shape, Start::Real(d), Start::Real(d), &params).unwrap();
        assert!(r.map.iter().enumerate().all(|(i, &j)| j as usize == i));
        assert!(r.from_fmap, "ties go to the first candidate");
        assert_eq!(
            RefineStart::from_name("select"),
            Some(RefineStart::Select(SelectStarts::default()))
        );
        let RefineStart::Select(w) = RefineStart::Select(select).with_orient_weight(1.5) else {
            unreachable!()
        };
        let weights: Vec<f64> = w.fits.iter().map(|c| c.orient_weight).collect();
        assert_eq!(weights, vec![1.5, 0.0, 0.0]);
        let d = SelectStarts::default().starts();
        let d: Vec<_> = d
            .iter()
            .map(|f| f.map(|f| (f.fit.k, f.orient_weight)))
            .collect();
        assert_eq!(d, vec![Some((50, DEFAULT_ORIENT_WEIGHT)), Some((50, 0.0))]);
    }

    #[test]
    fn pick_takes_the_lowest_score_of_the_criterion() {
        let refined = |energy: f64| super::super::Refined {
            map: vec![0],
            fmap: Mat::zeros(1, 1),
            schedule: vec![1],
            energy,
        };
        let cand = |cycle: f64, coverage: f64, orthogonality: f64, energy: f64| Candidate {
            fmap: None,
            ab: refined(energy),
            ba: refined(energy),
            scores: MapScores {
                cycle,
                coverage,
                orthogonality,
            },
        };
        let all = [
            cand(0.2, 0.9, 0.1, 3.0),
            cand(0.1, 0.7, 0.3, 2.0),
            cand(0.1, 0.8, 0.2, 1.0),
        ];
        assert_eq!(pick(&all, SelectCriterion::Cycle), 1, "ties to the first");
        assert_eq!(pick(&all, SelectCriterion::Coverage), 0);
        assert_eq!(pick(&all, SelectCriterion::Orthogonality), 0);
        assert_eq!(pick(&all, SelectCriterion::Energy), 2);
    }

    #[test]
    fn a_shape_maps_to_itself_and_inconsistent_faces_are_refused_with_the_cue() {
        let (mesh, c) = with_40_pairs(icosphere(3, 1.0));
        let shape = MapShape::new(&mesh, &c.record.values, c.record.vectors.as_ref()).unwrap();
        // Descriptors: the first eigenfunctions themselves (real start), no cue.
        let d = c.record.vectors.subcols(1, 8);
        let mut params = CorrespondParams {
            refine: Some(ZoomOutParams {
                k_start: 5,
                k_end: 30,
                samples: 0,
                ..Default::default()
            }),
            cue: None,
            start: RefineStart::Pointwise,
        };
        for start in [RefineStart::Pointwise, RefineStart::default()] {
            params.start = start;
            let r = correspond(&shape, &shape, Start::Real(d), Start::Real(d), &params).unwrap();
            assert!(
                r.map.iter().enumerate().all(|(i, &j)| j as usize == i),
                "{start:?}"
            );
            assert!(r.orientation.preserved > 0.999, "{:?}", r.orientation);
            assert_eq!(r.from_fmap, start != RefineStart::Pointwise);
        }
        assert_eq!(params.eigenpairs(20), 30);
        assert_eq!(CorrespondParams::default().eigenpairs(300), 300);
        // One face turned over: the cue refuses, naming the shape.
        let mut flipped = mesh.clone();
        flipped.faces[7].swap(1, 2);
        let fs = MapShape::new(&flipped, &c.record.values, c.record.vectors.as_ref()).unwrap();
        let cued = CorrespondParams {
            cue: Some(OrientationCue::default()),
            ..params
        };
        let e = correspond(&shape, &fs, Start::Real(d), Start::Real(d), &cued).unwrap_err();
        assert!(matches!(e, MapError::Orientation { shape: "B", .. }), "{e}");
        // Codes of different widths are refused.
        let s8 = signs_from_bytes(&vec![0; 642], 8, 642).unwrap();
        let s16 = signs_from_bytes(&vec![0; 1284], 16, 642).unwrap();
        let e = correspond(
            &shape,
            &shape,
            Start::Signs(s8.as_ref()),
            Start::Signs(s16.as_ref()),
            &params,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "descriptors differ: 8-bit codes on A, 16-bit on B"
        );
    }
}
