//! The descriptor methods compared in the evaluation, in one framework: LBSSD (the learned
//! binary descriptor), OSSD-LSH (a learned linear map of the same geometry vectors, then LSH),
//! HKS-LSH and WKS-LSH (the classic descriptors binarised by random hyperplanes), and real-valued
//! HKS and WKS with Euclidean matching as references.

use super::error::ExperimentError;
use crate::encoding::codes::{Codes, CodesError};
use crate::encoding::descriptors::{geometry_vectors, hks, wks, Lsh};
use crate::geometry::spectrum::PreparedShape;
use crate::learning::data::{stack_columns, TrainingData};
use crate::learning::fit::{fit_ossd, train_lbssd};
use crate::learning::model::TrainedModel;
use crate::learning::recipe::TrainConfig;
use crate::learning::train::Progress;
use faer::MatRef;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Dimension of the HKS and WKS baselines (pyFM's default).
pub const SPECTRAL_DIMS: usize = 100;

/// A method's name as used on the command line and in reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodKind {
    /// Learned binary spectral shape descriptor (this crate's model).
    Lbssd,
    /// Optimal spectral shape descriptor (linear map of geometry vectors) + LSH.
    OssdLsh,
    /// Heat kernel signature + LSH.
    HksLsh,
    /// Wave kernel signature + LSH.
    WksLsh,
    /// Real-valued HKS (100 `f32`), Euclidean matching.
    Hks,
    /// Real-valued WKS (100 `f32`), Euclidean matching.
    Wks,
}

impl MethodKind {
    /// All methods in report order.
    pub const ALL: [MethodKind; 6] = [
        MethodKind::Lbssd,
        MethodKind::OssdLsh,
        MethodKind::HksLsh,
        MethodKind::WksLsh,
        MethodKind::Hks,
        MethodKind::Wks,
    ];

    /// The command-line name (`lbssd`, `ossd-lsh`, `hks-lsh`, `wks-lsh`, `hks`, `wks`).
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Lbssd => "lbssd",
            MethodKind::OssdLsh => "ossd-lsh",
            MethodKind::HksLsh => "hks-lsh",
            MethodKind::WksLsh => "wks-lsh",
            MethodKind::Hks => "hks",
            MethodKind::Wks => "wks",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<MethodKind> {
        MethodKind::ALL.into_iter().find(|m| m.name() == s)
    }

    /// `true` for the binary (Hamming-matched) methods.
    pub fn is_binary(self) -> bool {
        !matches!(self, MethodKind::Hks | MethodKind::Wks)
    }

    /// Bytes per vertex of the stored descriptor at `bits` bits (binary methods) or for 100
    /// `f32` (real-valued ones).
    pub fn bytes_per_vertex(self, bits: usize) -> usize {
        if self.is_binary() {
            bits / 8
        } else {
            SPECTRAL_DIMS * 4
        }
    }
}

/// A shape's descriptors under one method.
#[derive(Clone, Debug, PartialEq)]
pub enum Descriptors {
    /// Binary codes (Hamming distance).
    Binary(Codes),
    /// Real vectors, `dim × #V` (Euclidean distance).
    Real(DMatrix<f32>),
}

/// Packs LSH projections (`r × n`) into codes of the matching width.
///
/// # Panics
/// When `r` is not one of the supported widths.
pub fn codes_from_signs(s: &DMatrix<f32>) -> Codes {
    use crate::encoding::descriptors::{pack_u64, pack_wide};
    match s.nrows() {
        16 => Codes::B16(pack_u64(s).into_iter().map(|c| c as u16).collect()),
        32 => Codes::B32(pack_u64(s).into_iter().map(|c| c as u32).collect()),
        64 => Codes::B64(pack_u64(s)),
        128 => Codes::B128(pack_wide::<2>(s)),
        192 => Codes::B192(pack_wide::<3>(s)),
        256 => Codes::B256(pack_wide::<4>(s)),
        r => panic!("unsupported code width {r}"),
    }
}

/// The raw (pre-binarisation) spectral descriptor of a method that is not learned end to end:
/// HKS or WKS (100 dimensions).
///
/// # Panics
/// For [`MethodKind::Lbssd`] and [`MethodKind::OssdLsh`], which need a trained model.
pub fn spectral_descriptor(
    kind: MethodKind,
    values: &[f64],
    vectors: MatRef<'_, f64>,
) -> DMatrix<f32> {
    match kind {
        MethodKind::Hks | MethodKind::HksLsh => hks(values, vectors, SPECTRAL_DIMS),
        MethodKind::Wks | MethodKind::WksLsh => wks(values, vectors, SPECTRAL_DIMS),
        _ => panic!("{} is a learned method", kind.name()),
    }
}

/// A fitted method: what is needed to describe any shape.
#[derive(Clone, Debug)]
pub enum Fitted {
    /// LBSSD: the trained model.
    Lbssd(TrainedModel),
    /// OSSD-LSH: the linear map (a one-layer identity-activation model over the geometry
    /// vectors, z-scored like LBSSD's) and the LSH fitted on its training outputs.
    OssdLsh(TrainedModel, Lsh),
    /// HKS-LSH or WKS-LSH: LSH fitted on the training shapes' descriptors.
    SpectralLsh(MethodKind, Lsh),
    /// Real-valued HKS or WKS (nothing to fit).
    Spectral(MethodKind),
}

impl Fitted {
    /// The method.
    pub fn kind(&self) -> MethodKind {
        match self {
            Fitted::Lbssd(_) => MethodKind::Lbssd,
            Fitted::OssdLsh(..) => MethodKind::OssdLsh,
            Fitted::SpectralLsh(k, _) | Fitted::Spectral(k) => *k,
        }
    }

    /// Describes one shape from its unit-area spectrum (LBSSD through the bit-exact encoder,
    /// [`TrainedModel::encode_exact`]).
    ///
    /// # Errors
    /// The encoder's error (too few eigenpairs, non-finite values).
    pub fn describe(
        &self,
        values: &[f64],
        vectors: MatRef<'_, f64>,
    ) -> Result<Descriptors, CodesError> {
        Ok(match self {
            Fitted::Lbssd(model) => Descriptors::Binary(model.encode_exact(values, vectors)?),
            Fitted::OssdLsh(map, lsh) => {
                let s = map.eigenpairs.min(values.len());
                let g = geometry_vectors(&map.spline, &values[..s], vectors.subcols(0, s))?;
                let y = map.mlp.output({
                    let mut x = g;
                    map.normalise(&mut x);
                    x
                });
                Descriptors::Binary(codes_from_signs(&lsh.project(&y)))
            }
            Fitted::SpectralLsh(kind, lsh) => {
                let d = spectral_descriptor(*kind, values, vectors);
                Descriptors::Binary(codes_from_signs(&lsh.project(&d)))
            }
            Fitted::Spectral(kind) => {
                Descriptors::Real(spectral_descriptor(*kind, values, vectors))
            }
        })
    }
}

/// LSH fitted on the training shapes' descriptors (`dim × #V` each), stacked in shape order.
pub fn fit_lsh(training: &[DMatrix<f32>], bits: usize, seed: u64) -> Lsh {
    let dim = training.first().map_or(0, |m| m.nrows());
    Lsh::fit(&stack_columns(dim, training), bits, seed)
}

/// Fits a method for `bits` bits (the bit count is ignored by the real-valued methods).
pub fn fit_method(
    kind: MethodKind,
    bits: usize,
    shapes: &[PreparedShape],
    data: &TrainingData,
    cfg: &TrainConfig,
    report: &mut dyn FnMut(&Progress),
) -> Fitted {
    match kind {
        MethodKind::Lbssd => {
            let cfg = TrainConfig {
                bits,
                ..cfg.clone()
            };
            Fitted::Lbssd(train_lbssd(data, &cfg, report).0)
        }
        MethodKind::OssdLsh => {
            let dims = bits.max(32);
            let (map, _, x) = fit_ossd(data, cfg, dims, report);
            let out = map.mlp.output(x);
            // One block already: no stacking copy.
            Fitted::OssdLsh(map, Lsh::fit(&out, bits, cfg.seed ^ 0x15))
        }
        MethodKind::HksLsh | MethodKind::WksLsh => {
            let descs: Vec<DMatrix<f32>> = shapes
                .iter()
                .map(|p| spectral_descriptor(kind, &p.values, p.vectors.as_ref()))
                .collect();
            Fitted::SpectralLsh(kind, fit_lsh(&descs, bits, cfg.seed ^ 0x1a5))
        }
        MethodKind::Hks | MethodKind::Wks => Fitted::Spectral(kind),
    }
}

/// Describes every shape with a fitted method (in parallel), once, for all the pairs it is in.
///
/// # Errors
/// [`ExperimentError::Codes`] naming the shape that cannot be described.
pub fn describe_all(
    fitted: &Fitted,
    shapes: &[PreparedShape],
) -> Result<Vec<Descriptors>, ExperimentError> {
    shapes
        .par_iter()
        .map(|p| {
            fitted
                .describe(&p.values, p.vectors.as_ref())
                .map_err(|source| ExperimentError::Codes {
                    shape: p.name.clone(),
                    source,
                })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_storage_sizes() {
        for m in MethodKind::ALL {
            assert_eq!(MethodKind::parse(m.name()), Some(m));
        }
        assert_eq!(MethodKind::parse("sift"), None);
        assert_eq!(MethodKind::Lbssd.bytes_per_vertex(64), 8);
        assert_eq!(MethodKind::Wks.bytes_per_vertex(64), 400);
    }

    #[test]
    fn sign_packing_matches_every_width() {
        for r in [16, 32, 64, 128, 192, 256] {
            let s = DMatrix::from_fn(r, 5, |i, j| if (i * 7 + j) % 3 == 0 { 1.0 } else { -1.0 });
            let c = codes_from_signs(&s);
            assert_eq!((c.bits(), c.len()), (r, 5));
        }
    }
}
