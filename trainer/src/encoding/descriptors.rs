//! Per-vertex spectral descriptors from a shape's eigenpairs: the geometry vector of Eq. 5 (the
//! LBSSD and OSSD input), HKS and WKS (the baselines, pyFM conventions), and random-hyperplane
//! LSH binarisation.
//!
//! Every function takes the spectrum of the **unit-area** shape (`L φ = λ M φ`, `L` the PSD
//! cotangent stiffness, `M` the lumped mass, `Φᵀ M Φ = I`): `values` ascending (`s` values) and
//! `vectors` as a `#V × s` matrix whose column `k` belongs to `values[k]`. Outputs are
//! column-per-vertex matrices (`dim × #V`, `f32`), the layout the trainer's network consumes.

use faer::MatRef;
use lbssd_core::SplineTable;
use nalgebra::DMatrix;

/// Fits the spline table of Eq. 5 on training eigenvalues: `m` bases, knots evenly spaced so that
/// the bases form a partition of unity on `[0, q]`, where `q` is the `percentile`-th percentile
/// (0–100; the OSSD convention is 99) of all `eigenvalues` pooled. That is spacing
/// `h = q / (m − 3)` and origin `−3h` (basis `j` covers `[(j − 3)h, (j + 1)h)`). Eigenvalues
/// above `q + h` get no weight.
///
/// # Panics
/// When `m < 4`, `eigenvalues` is empty, or the percentile is non-positive (programming errors).
pub fn fit_spline(eigenvalues: &[f64], m: u16, percentile: f64) -> SplineTable {
    assert!(m >= 4, "a cubic B-spline table needs at least 4 bases");
    assert!(
        !eigenvalues.is_empty(),
        "no eigenvalues to fit the spline on"
    );
    let mut v: Vec<f64> = eigenvalues
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    let q = quantile_sorted(&v, percentile / 100.0);
    assert!(q > 0.0, "spline upper knot must be positive (got {q})");
    let spacing = q / f64::from(m - 3);
    SplineTable {
        bases: m,
        origin: (-3.0 * spacing) as f32,
        spacing: spacing as f32,
    }
}

/// Linear-interpolation quantile (`p ∈ [0, 1]`) of ascending `v` (NumPy's default method).
fn quantile_sorted(v: &[f64], p: f64) -> f64 {
    let pos = p.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The L2-normalised geometry vectors `g(x) = Σ_k b(λ_k) φ_k(x)²` (Eq. 5) of every vertex, as an
/// `m × #V` matrix. Uses the first `s = min(values.len(), vectors.ncols())` eigenpairs and exactly
/// the core's spline taps (computed in `f64`, rounded to `f32` once), then accumulates in `f64`,
/// so it agrees with `lbssd_core::Model::geometry_vector` to about 1e-6.
///
/// # Errors
/// Returns the core's error for a non-finite eigenvalue.
pub fn geometry_vectors(
    table: &SplineTable,
    values: &[f64],
    vectors: MatRef<'_, f64>,
) -> Result<DMatrix<f32>, lbssd_core::Error> {
    let s = values.len().min(vectors.ncols());
    let m = usize::from(table.bases);
    let taps = values[..s]
        .iter()
        .map(|&l| table.tap(l as f32))
        .collect::<Result<Vec<_>, _>>()?;
    let n = vectors.nrows();
    let mut out = DMatrix::<f32>::zeros(m, n);
    let mut g = vec![0.0f64; m];
    for x in 0..n {
        g.iter_mut().for_each(|v| *v = 0.0);
        for (k, tap) in taps.iter().enumerate() {
            // The core squares the f32 entry; do the same so both see identical inputs.
            let phi = f64::from(vectors[(x, k)] as f32);
            let p2 = phi * phi;
            let first = usize::from(tap.first);
            for (j, w) in tap.weights.iter().enumerate() {
                g[first + j] += f64::from(*w) * p2;
            }
        }
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        let inv = if norm > 0.0 { 1.0 / norm } else { 0.0 };
        for (j, v) in g.iter().enumerate() {
            out[(j, x)] = (v * inv) as f32;
        }
    }
    Ok(out)
}

/// The index of the first eigenvalue above `1e-5`·max (the first non-zero one, `λ_1`).
fn first_nonzero(values: &[f64]) -> usize {
    let max = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    values
        .iter()
        .position(|v| *v > 1e-5 * max.max(1.0))
        .unwrap_or(values.len())
}

/// The scaled heat kernel signature (Sun et al.; pyFM's `HKS_sc`): for `count` times
/// `t = geomspace(4 ln 10 / λ_max, 4 ln 10 / λ_1, count)`,
/// `hks(x, t) = Σ_k e^{−tλ_k} φ_k(x)² / Σ_k e^{−tλ_k}`. Returns `count × #V`.
pub fn hks(values: &[f64], vectors: MatRef<'_, f64>, count: usize) -> DMatrix<f32> {
    let s = values.len().min(vectors.ncols());
    let values = &values[..s];
    let l1 = values[first_nonzero(values).min(s - 1)];
    let lmax = values[s - 1];
    let (t0, t1) = ((4.0 * 10f64.ln() / lmax).ln(), (4.0 * 10f64.ln() / l1).ln());
    let times: Vec<f64> = (0..count)
        .map(|i| {
            let a = if count > 1 {
                i as f64 / (count - 1) as f64
            } else {
                0.0
            };
            (t0 + a * (t1 - t0)).exp()
        })
        .collect();
    let coefs: Vec<Vec<f64>> = times
        .iter()
        .map(|t| values.iter().map(|l| (-t * l).exp()).collect())
        .collect();
    spectral_filter(&coefs, vectors)
}

/// The wave kernel signature (Aubry et al.; pyFM conventions): eigenvalues `≤ 1e-5` are dropped;
/// `e_k = ln λ_k`, `σ = 7 (e_max − e_min) / count`, energies
/// `linspace(e_min + 2σ, e_max − 2σ, count)`, weights `exp(−(E − e_k)² / 2σ²)`, and each energy
/// normalised by its weight sum. Returns `count × #V`: the values of
/// [`crate::geometry::refine::spectral_ops::wks`] (one implementation, which the functional-map
/// fit of `lbssd correspond` uses too), rounded to `f32`.
pub fn wks(values: &[f64], vectors: MatRef<'_, f64>, count: usize) -> DMatrix<f32> {
    let w = crate::geometry::refine::spectral_ops::wks(values, vectors, count);
    DMatrix::from_fn(count, vectors.nrows(), |f, x| w[(x, f)] as f32)
}

/// `out[(f, x)] = Σ_k c_fk φ_k(x)² / Σ_k c_fk`.
fn spectral_filter(coefs: &[Vec<f64>], vectors: MatRef<'_, f64>) -> DMatrix<f32> {
    let n = vectors.nrows();
    let mut out = DMatrix::<f32>::zeros(coefs.len(), n);
    let sums: Vec<f64> = coefs.iter().map(|c| c.iter().sum::<f64>()).collect();
    let mut sq = vec![0.0f64; coefs.first().map_or(0, Vec::len)];
    for x in 0..n {
        for (k, v) in sq.iter_mut().enumerate() {
            let p = vectors[(x, k)];
            *v = p * p;
        }
        for (f, c) in coefs.iter().enumerate() {
            let acc: f64 = c.iter().zip(&sq).map(|(a, b)| a * b).sum();
            out[(f, x)] = (acc / sums[f]) as f32;
        }
    }
    out
}

/// Random-hyperplane LSH (SimHash): `r` Gaussian directions; bit `i` of a vector `x` is
/// `⟨w_i, x − c⟩ > 0` for a centre `c`. The "-LSH" baselines use it on HKS, WKS and OSSD outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Lsh {
    /// The centre `c` subtracted before projecting (`dim`).
    pub centre: Vec<f32>,
    /// `r × dim` Gaussian directions.
    pub planes: DMatrix<f32>,
}

impl Lsh {
    /// `bits` hyperplanes for `dim`-dimensional inputs centred on the column mean of `fit`
    /// (`dim × n`), from `seed`.
    pub fn fit(fit: &DMatrix<f32>, bits: usize, seed: u64) -> Self {
        let dim = fit.nrows();
        let n = fit.ncols().max(1) as f64;
        let centre = (0..dim)
            .map(|d| (fit.row(d).iter().map(|v| f64::from(*v)).sum::<f64>() / n) as f32)
            .collect();
        let mut rng = lbssd_core::SplitMix64(seed);
        let planes = DMatrix::from_fn(bits, dim, |_, _| rng.normal() as f32);
        Lsh { centre, planes }
    }

    /// The projections `W (x − c)` of `x` (`dim × n`), `r × n`; bits are the positive entries.
    pub fn project(&self, x: &DMatrix<f32>) -> DMatrix<f32> {
        let mut xc = x.clone();
        for mut col in xc.column_iter_mut() {
            for (v, c) in col.iter_mut().zip(&self.centre) {
                *v -= c;
            }
        }
        &self.planes * xc
    }
}

/// Packs sign bits of `s` (`r × n`, `r ≤ 64`) into `u64` codes: bit `i` of code `x` is
/// `s[(i, x)] > 0` (the core's bit order).
///
/// # Panics
/// When `s` has more than 64 rows (use [`pack_wide`]).
pub fn pack_u64(s: &DMatrix<f32>) -> Vec<u64> {
    assert!(s.nrows() <= 64, "pack_u64 takes at most 64 bits");
    s.column_iter()
        .map(|col| {
            col.iter()
                .enumerate()
                .fold(0u64, |c, (i, v)| if *v > 0.0 { c | (1 << i) } else { c })
        })
        .collect()
}

/// Packs sign bits of `s` (`r × n`, `r ≤ 64·N`) into `[u64; N]` codes (the core's bit order).
///
/// # Panics
/// When `s` has more than `64·N` rows.
pub fn pack_wide<const N: usize>(s: &DMatrix<f32>) -> Vec<[u64; N]> {
    assert!(s.nrows() <= 64 * N, "too many bits for [u64; N]");
    s.column_iter()
        .map(|col| {
            let mut c = [0u64; N];
            for (i, v) in col.iter().enumerate() {
                if *v > 0.0 {
                    c[i / 64] |= 1 << (i % 64);
                }
            }
            c
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// Eigenvectors of a "shape" made of orthonormal indicator-like columns, for analytic checks.
    fn toy_spectrum(n: usize, s: usize) -> (Vec<f64>, Mat<f64>) {
        let values: Vec<f64> = (0..s).map(|k| 10.0 * k as f64).collect();
        let vectors = Mat::from_fn(n, s, |x, k| (((x + 1) * (k + 1)) as f64 * 0.37).sin());
        (values, vectors)
    }

    #[test]
    fn spline_fit_places_the_percentile_at_the_last_full_knot() {
        let eig: Vec<f64> = (0..=100).map(|v| v as f64).collect();
        let t = fit_spline(&eig, 13, 99.0);
        assert!((f64::from(t.spacing) - 99.0 / 10.0).abs() < 1e-5);
        assert!((f64::from(t.origin) + 3.0 * 9.9).abs() < 1e-4);
        // Partition of unity on [0, q].
        for l in [0.0f32, 1.0, 50.0, 98.9] {
            let w: f32 = t.tap(l).unwrap().weights.iter().sum();
            assert!((w - 1.0).abs() < 1e-5, "λ={l}: {w}");
        }
    }

    #[test]
    fn geometry_vectors_are_unit_and_match_a_dense_evaluation() {
        let (values, vectors) = toy_spectrum(30, 20);
        let table = fit_spline(&values, 8, 99.0);
        let g = geometry_vectors(&table, &values, vectors.as_ref()).unwrap();
        assert_eq!((g.nrows(), g.ncols()), (8, 30));
        for x in 0..30 {
            let mut dense = [0.0f64; 8];
            for (k, l) in values.iter().enumerate() {
                let phi = vectors[(x, k)];
                for (j, d) in dense.iter_mut().enumerate() {
                    let u = (l - f64::from(table.origin)) / f64::from(table.spacing) - j as f64;
                    *d += lbssd_core::cubic_bspline(u) * phi * phi;
                }
            }
            let norm = dense.iter().map(|v| v * v).sum::<f64>().sqrt();
            for j in 0..8 {
                assert!((f64::from(g[(j, x)]) - dense[j] / norm).abs() < 1e-5);
            }
            assert!((g.column(x).norm() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn hks_and_wks_are_normalised_weighted_averages() {
        // With all φ_k(x)² equal to c, every filter returns exactly c.
        let values: Vec<f64> = (0..50).map(|k| 3.0 * k as f64).collect();
        let c = 0.7f64;
        let vectors = Mat::from_fn(5, 50, |_, k| if k % 2 == 0 { c.sqrt() } else { -c.sqrt() });
        for d in [
            hks(&values, vectors.as_ref(), 16),
            wks(&values, vectors.as_ref(), 16),
        ] {
            assert_eq!(d.nrows(), 16);
            for v in d.iter() {
                assert!((f64::from(*v) - c).abs() < 1e-6, "{v}");
            }
        }
        // HKS at the smallest time weights all eigenpairs; at the largest, mostly λ_0 and λ_1.
        let vectors = Mat::from_fn(1, 50, |_, k| if k == 0 { 1.0 } else { 0.0 });
        let h = hks(&values, vectors.as_ref(), 10);
        assert!(h[(9, 0)] > h[(0, 0)]);
        // WKS ignores the zero eigenvalue entirely.
        let w = wks(&values, vectors.as_ref(), 10);
        assert!(w.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn lsh_bits_follow_the_hyperplanes() {
        let x = DMatrix::from_fn(6, 40, |i, j| ((i * 5 + j * 11) as f32 * 0.3).sin());
        let lsh = Lsh::fit(&x, 32, 7);
        let p = lsh.project(&x);
        let codes = pack_u64(&p);
        for (j, code) in codes.iter().enumerate() {
            for i in 0..32 {
                assert_eq!(code >> i & 1 == 1, p[(i, j)] > 0.0);
            }
            assert_eq!(code >> 32, 0);
        }
        // Centring: projections of the centre itself are zero.
        let c = DMatrix::from_column_slice(6, 1, &lsh.centre);
        assert!(lsh.project(&c).amax() < 1e-5);
        let wide = pack_wide::<2>(&DMatrix::from_fn(100, 3, |i, j| {
            if (i + j) % 3 == 0 {
                1.0
            } else {
                -1.0
            }
        }));
        assert_eq!(wide[0][0] & 1, 1);
        assert_eq!(wide[0][1] >> 35 & 1, 1); // bit 99: 99 % 3 == 0, set
        assert_eq!(wide[0][1] >> 34 & 1, 0); // bit 98: not set
        assert_eq!(wide[1][0] & 1, 0); // vertex 1, bit 0: (0 + 1) % 3 != 0
    }
}
