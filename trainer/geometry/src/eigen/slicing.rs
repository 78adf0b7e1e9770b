//! Spectrum slicing: the `k` smallest eigenpairs as the union of `S` independent shift-invert
//! Lanczos runs, each converging only the eigenvalues near its own shift.
//!
//! The cost of a Lanczos run with full re-orthogonalisation grows with the square of its basis
//! size, and the basis needed grows with the number of wanted pairs, so `S` runs of `k/S` pairs
//! each cost about `1/S` of one run of `k` (the triangular solves, linear in the basis size, stay
//! the same). The runs are independent and run in parallel on `params.threads` threads.
//!
//! # Shifts and counts
//! The bottom run takes `β` shares of the pairs and every other run one (`β` =
//! `BOTTOM_SHARE_SQUARED` = 1.4 when the bottom run uses the squared operator, else
//! `BOTTOM_SHARE` = 1.15: its window is one-sided and converges fastest; measured so that both
//! runs of a two-slice solve finish within 5–18% of each other on SCAPE mesh018 and TOSCA
//! horse5). The bottom
//! shift is `σ₀ = params.shift`, or `min(params.shift, −4π/area)` when the bottom run squares
//! its operator (automatic power, see `EigenParams::power`). Shifts `σ₁ < … < σ_{S−1}` are
//! placed in the middle of their runs' shares of the eigenvalue indices: first from Weyl's law
//! for surfaces (`λ_j ≈ 4π j / area`, area = `Σ M`), then corrected with the exact counts. The count `ν(σ)` of eigenvalues below σ comes
//! for free from the `LDLᵀ` factorisation of `L − σM` that the run at σ needs anyway: by
//! Sylvester's law of inertia it is the number of negative pivots.
//!
//! # Windows and the merge
//! Between two shifts a split point `s_i` divides the eigenvalues between the two runs. Each run
//! converges every Ritz value within a distance of its shift that reaches `ov_i` beyond each of
//! its split points, so around every split both neighbours hold converged pairs. The merge cuts
//! each overlap zone at its widest gap between computed eigenvalues (so a cluster is never torn
//! apart and no eigenvalue is taken twice), then checks the count of every interval
//! `(σ_{i−1}, σ_i)` against `ν(σ_i) − ν(σ_{i−1})` and, above the last shift, factors once more at
//! a point `τ` in a gap just past the `k`-th eigenvalue and checks `ν(τ)`. Any mismatch (a
//! missing or a duplicated eigenvalue), a failed factorisation or a run that does not converge
//! makes [`solve`] return `Ok(None)`, and the caller falls back to the single-shift solve.

use super::factor::{LdltFactor, ShiftedPencil};
use super::lanczos::{self, RunOutput, Target};
use super::{EigenError, EigenParams, SolveStats};
use faer::{Mat, Par};
use sprs::CsMat;

/// Relative overlap of neighbouring windows: each run converges this fraction of the distance
/// between two shifts beyond the split point.
const OVERLAP: f64 = 0.1;

/// Pairs converged beyond the `k`-th above the last shift, to place the final count check in a
/// gap (`τ` between two of them).
const TOP_GUARDS: usize = 4;

/// Share of the pairs given to the bottom run relative to each of the others.
const BOTTOM_SHARE: f64 = 1.15;

/// [`BOTTOM_SHARE`] when the bottom run uses the squared operator.
const BOTTOM_SHARE_SQUARED: f64 = 1.4;

/// Attempts at placing the shifts before giving up.
const PLACEMENT_ATTEMPTS: usize = 5;

/// Number of slices chosen automatically for `k` pairs on `threads` threads
/// (`EigenParams::slices == 0`): 1 (the plain solve) on one thread or below `k = 120`, else one
/// per thread but at most one per about 75 pairs, between 2 and 8. On one thread slicing saves
/// no time (measured: 4 slices of SCAPE mesh018 take the same CPU time as the plain solve, the
/// smaller bases being offset by the overlaps, the extra factorisations and the per-slice
/// refinements), so it only pays when the slices run in parallel; and more slices than threads
/// only add that overhead (two threads, 300 pairs: 2 slices 1.32–1.35 s against 1.36–1.59 s for 4
/// on SCAPE mesh018, 5.4–6.4 s against 6.4–7.2 s on TOSCA michael0).
pub(super) fn auto_slices(k: usize, threads: usize) -> usize {
    if k < 120 || threads < 2 {
        1
    } else {
        threads.min((k as f64 / 75.0).round() as usize).clamp(2, 8)
    }
}

/// Eigenvalues (ascending), eigenvectors (one column each) and the counters of a solve.
type Pairs = (Vec<f64>, Mat<f64>, SolveStats);

/// One slice: its shift, factorisation and what its run must converge.
struct Slice<'a> {
    factor: LdltFactor<'a>,
    target: Target,
    subspace: usize,
}

/// The `k = params.k` smallest eigenpairs from `slices ≥ 2` runs (see the module docs), values
/// ascending, vectors M-orthonormal up to the cross-slice orthogonality; `Ok(None)` when slicing
/// could not be completed and verified, so the caller must use the plain solve.
///
/// Phases: [`place_shifts`] (the shifts and their exact counts), [`plan_slices`] (each run's
/// window and basis), the runs in parallel ([`run_slices`]), [`merge`] (cut the overlaps and
/// check every count), and the assembly of the result ([`assemble`]).
///
/// # Errors
/// [`EigenError::Factor`] when `L` or `M` hold non-finite values or memory runs out.
pub(super) fn solve(
    l: &CsMat<f64>,
    mass: &[f64],
    params: &EigenParams,
    slices: usize,
) -> Result<Option<Pairs>, EigenError> {
    debug_assert!(slices >= 2);
    let pencil = ShiftedPencil::new(l, mass)?;
    let pool = crate::par::Pool::new(params.threads)
        .ok_or(EigenError::BadParams("could not start the worker threads"))?;
    let Some(placed) = place_shifts(&pencil, &pool, mass, params, slices)? else {
        return Ok(None);
    };
    let Some((runs, windows)) = plan_slices(placed, params, mass.len()) else {
        return Ok(None);
    };
    let Some(outs) = run_slices(&pool, l, mass, &runs, params, windows.bottom_power)? else {
        return Ok(None);
    };
    let Some(picked) = merge(&pencil, &outs, &windows, params.k)? else {
        return Ok(None);
    };
    Ok(Some(assemble(
        &picked,
        &outs,
        &runs,
        &windows,
        params.k,
        mass.len(),
    )))
}

/// The shifts of a sliced solve, bottom first, with their factorisations and exact counts.
struct Placement<'a> {
    /// `σ₀ < σ₁ < … < σ_{S−1}`.
    shift: Vec<f64>,
    /// `ν(σ_i)`, the eigenvalues below each shift (0 below the bottom one).
    count: Vec<usize>,
    /// `LDLᵀ` of `L − σ_i M`, one per shift.
    factors: Vec<LdltFactor<'a>>,
    /// Boundary `i` between run `i − 1` and run `i`, in (fractional) eigenvalue indices.
    edge: Vec<f64>,
    /// The bottom run's operator power (2: squared, at `σ₀ = min(σ, −4π/area)`).
    bottom_power: usize,
}

/// Places the `slices` shifts (see the module docs, "Shifts and counts"): the bottom one at the
/// parameters' shift (or the squared run's), the others from Weyl's law, corrected up to
/// [`PLACEMENT_ATTEMPTS`] times with the exact counts from their factorisations. `Ok(None)` when
/// no placement with counts near their targets was found.
fn place_shifts<'a>(
    pencil: &'a ShiftedPencil,
    pool: &crate::par::Pool,
    mass: &[f64],
    params: &EigenParams,
    s_count: usize,
) -> Result<Option<Placement<'a>>, EigenError> {
    let k = params.k;
    // Boundary i (between run i−1 and run i) at `edge[i]` eigenvalues; the bottom run, whose
    // window is one-sided and converges fastest, takes `BOTTOM_SHARE` times a plain share.
    // Unless power 1 is asked for, the bottom run uses the squared operator at
    // min(σ, −4π/area) (see `EigenParams::power`), cheaper per pair, and a larger share.
    let area: f64 = mass.iter().sum();
    let bottom_power = if params.power == 1 { 1 } else { 2 };
    let (bottom_shift, bottom_share) = if bottom_power == 2 {
        (
            super::squared_shift(params.shift, mass),
            BOTTOM_SHARE_SQUARED,
        )
    } else {
        (params.shift, BOTTOM_SHARE)
    };
    let plain = k as f64 / (s_count as f64 - 1.0 + bottom_share);
    let edge: Vec<f64> = (0..=s_count)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                plain * (bottom_share + (i - 1) as f64)
            }
        })
        .collect();
    // Each upper shift in the middle of its run's share.
    let targets: Vec<f64> = (1..s_count)
        .map(|i| 0.5 * (edge[i] + edge[i + 1]))
        .collect();
    let mut sigmas: Vec<f64> = targets
        .iter()
        .map(|t| 4.0 * std::f64::consts::PI * t / area)
        .collect();
    let mut placed: Option<Vec<LdltFactor<'_>>> = None;
    // The bottom factorisation runs alongside the first attempt's; L − σ₀M must be positive
    // definite (no eigenvalue below σ₀).
    let mut bottom: Option<LdltFactor<'_>> = None;
    for _ in 0..PLACEMENT_ATTEMPTS {
        let need_bottom = bottom.is_none();
        let (b0, factors) = pool.install(|| {
            crate::par::join(
                || need_bottom.then(|| pencil.factor(bottom_shift)),
                || {
                    crate::par::map(&sigmas, |_, &s| factor_near(pencil, s))
                        .into_iter()
                        .collect::<Result<Vec<_>, _>>()
                },
            )
        });
        if let Some(b0) = b0 {
            match b0? {
                Some(f) if f.negative_pivots() == 0 => bottom = Some(f),
                _ => return Ok(None),
            }
        }
        let Some(factors) = factors?.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(None);
        };
        let counts: Vec<usize> = factors.iter().map(|f| f.negative_pivots()).collect();
        let good = counts.iter().zip(&targets).all(|(&c, &t)| {
            let c = c as f64;
            c >= 0.7 * t && c <= 1.3 * t
        }) && counts.windows(2).all(|w| w[1] > w[0])
            && counts.last().is_some_and(|&c| c < k);
        if good {
            placed = Some(factors);
            break;
        }
        // Counts grow about linearly with λ on a surface: rescale each shift by target/count.
        for ((s, &c), &t) in sigmas.iter_mut().zip(&counts).zip(&targets) {
            let ratio = if c == 0 {
                4.0
            } else {
                (t / c as f64).clamp(0.25, 4.0)
            };
            *s *= ratio;
        }
        let sorted = sigmas.windows(2).all(|w| w[1] > w[0]);
        if !sorted || sigmas.iter().any(|s| !(s.is_finite() && *s > bottom_shift)) {
            return Ok(None);
        }
    }
    let (Some(upper), Some(bottom)) = (placed, bottom) else {
        return Ok(None);
    };
    let mut shift: Vec<f64> = vec![bottom_shift];
    shift.extend(upper.iter().map(|f| f.shift()));
    let mut count: Vec<usize> = vec![0];
    count.extend(upper.iter().map(|f| f.negative_pivots()));
    let mut factors = vec![bottom];
    factors.extend(upper);
    Ok(Some(Placement {
        shift,
        count,
        factors,
        edge,
        bottom_power,
    }))
}

/// A pair the merge keeps: `(eigenvalue, run, column of that run's vectors)`.
type Picked = (f64, usize, usize);

/// Where the runs' windows meet (see the module docs, "Windows and the merge").
struct Windows {
    /// The shifts, bottom first.
    shift: Vec<f64>,
    /// Their counts `ν(σ_i)`.
    count: Vec<usize>,
    /// Split point `s_i` between run `i − 1` and run `i` (`split[0]` unused).
    split: Vec<f64>,
    /// Half-width `ov_i` of the overlap zone around `s_i`.
    ov: Vec<f64>,
    /// Pairs the top run converges above its shift (`k` minus those below it, plus guards).
    top_need: usize,
    /// The bottom run's operator power.
    bottom_power: usize,
}

/// Each run's window (from its split points and overlaps), the pairs expected in it, its basis
/// size and when to start testing convergence. `None` when a run would need a basis close to
/// the problem's order.
fn plan_slices<'a>(
    placed: Placement<'a>,
    params: &EigenParams,
    n: usize,
) -> Option<(Vec<Slice<'a>>, Windows)> {
    let (k, b) = (params.k, params.block_size);
    let Placement {
        shift,
        count,
        factors,
        edge,
        bottom_power,
    } = placed;
    let s_count = shift.len();
    // Split points s_i (i = 1..S−1) between run i−1 and run i, at the interpolated index i·k/S,
    // and the half-widths ov_i of the overlap zones around them.
    let mut split = vec![f64::NEG_INFINITY; s_count];
    let mut ov = vec![0.0; s_count];
    for i in 1..s_count {
        let (a, c) = (shift[i - 1], shift[i]);
        let (na, nc) = (count[i - 1] as f64, count[i] as f64);
        let frac = ((edge[i] - na) / (nc - na).max(1.0)).clamp(0.3, 0.8);
        split[i] = a + frac * (c - a);
        ov[i] = OVERLAP * (c - a);
    }
    // Expected number of eigenvalues below x (piecewise linear through the counts).
    let density_top = (count[s_count - 1] as f64 - count[s_count - 2] as f64)
        / (shift[s_count - 1] - shift[s_count - 2]);
    let est_below = |x: f64| -> f64 {
        if x <= shift[0] {
            return 0.0;
        }
        for i in 1..s_count {
            if x <= shift[i] {
                let t = (x - shift[i - 1]) / (shift[i] - shift[i - 1]);
                return count[i - 1] as f64 + t * (count[i] as f64 - count[i - 1] as f64);
            }
        }
        count[s_count - 1] as f64 + (x - shift[s_count - 1]) * density_top
    };
    let top_need = k - count[s_count - 1] + TOP_GUARDS;
    let mut runs: Vec<Slice<'a>> = Vec::with_capacity(s_count);
    for (i, factor) in factors.into_iter().enumerate() {
        let sigma = shift[i];
        let left = if i == 0 {
            0.0
        } else {
            sigma - (split[i] - ov[i])
        };
        let (right, above) = if i + 1 < s_count {
            ((split[i + 1] + ov[i + 1]) - sigma, 0)
        } else {
            (0.0, top_need)
        };
        // Expected pairs within the window, and above σ for the top run.
        let mut expected = est_below(sigma + right) - est_below(sigma - left);
        if above > 0 {
            expected += above as f64;
        }
        let expected = expected.ceil() as usize;
        // Measured on real meshes, converging j pairs nearest a shift takes a basis of about
        // 2.6 j + 180 columns; leave room beyond that (the run stops as soon as it has
        // converged) so that a slice does not restart.
        let subspace = ((13 * expected).div_ceil(5) + 256).div_ceil(b) * b;
        if subspace + 2 * b >= n {
            return None;
        }
        runs.push(Slice {
            factor,
            target: Target {
                above,
                cut_below: if left > 0.0 {
                    1.0 / left
                } else {
                    f64::INFINITY
                },
                cut_above: if right > 0.0 {
                    1.0 / right
                } else {
                    f64::INFINITY
                },
                // First test a little before the measured basis size (2.6 j + 180): earlier
                // tests cannot succeed and each costs a dense eigensolve of the projection.
                // With the squared operator (bottom run) pairs converge sooner, about 2.4
                // columns per pair (a 300-pair plain solve of a SCAPE pose: 752 columns).
                min_dim: if i == 0 && bottom_power == 2 {
                    (11 * expected).div_ceil(5) + b
                } else {
                    (13 * expected).div_ceil(5) + 100
                }
                .min(subspace),
            },
            subspace,
        });
    }
    let windows = Windows {
        shift,
        count,
        split,
        ov,
        top_need,
        bottom_power,
    };
    Some((runs, windows))
}

/// Every run's Lanczos, in parallel on `pool` (run `i` seeded from `params.seed` and `i`; the
/// bottom one with `bottom_power`). `Ok(None)` when a run does not converge.
fn run_slices(
    pool: &crate::par::Pool,
    l: &CsMat<f64>,
    mass: &[f64],
    runs: &[Slice<'_>],
    params: &EigenParams,
    bottom_power: usize,
) -> Result<Option<Vec<RunOutput>>, EigenError> {
    let outputs: Vec<Result<RunOutput, EigenError>> = pool.install(|| {
        crate::par::map(runs, |i, r| {
            let seed = params
                .seed
                .wrapping_add((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            lanczos::run(
                l,
                mass,
                &r.factor,
                r.target,
                r.subspace,
                if i == 0 { bottom_power } else { 1 },
                params,
                seed,
                Par::Seq,
            )
        })
    });
    let mut outs = Vec::with_capacity(runs.len());
    for o in outputs {
        match o {
            Ok(o) => outs.push(o),
            Err(EigenError::NotConverged { .. } | EigenError::DenseEigen) => return Ok(None),
            Err(e) => return Err(e),
        }
    }
    Ok(Some(outs))
}

/// The merge: cut each overlap zone at its widest gap, pick every run's pairs between its cuts,
/// and check the counts of every interval between shifts and, with one more factorisation at
/// `τ` in a gap just past the `k`-th eigenvalue, above the last shift. Returns the picked
/// `(value, run, column)` in ascending order, or `Ok(None)` on any mismatch (a missing or
/// duplicated eigenvalue).
fn merge(
    pencil: &ShiftedPencil,
    outs: &[RunOutput],
    w: &Windows,
    k: usize,
) -> Result<Option<Vec<Picked>>, EigenError> {
    let Windows {
        shift,
        count,
        split,
        ov,
        top_need,
        ..
    } = w;
    let (s_count, top_need) = (shift.len(), *top_need);
    // Cuts: cut[i] separates run i−1 (below) from run i (at or above).
    let mut cut = vec![f64::NEG_INFINITY; s_count + 1];
    cut[s_count] = f64::INFINITY;
    for i in 1..s_count {
        let (zl, zh) = (split[i] - ov[i], split[i] + ov[i]);
        let mut pts: Vec<f64> = outs[i - 1]
            .values
            .iter()
            .chain(outs[i].values.iter())
            .copied()
            .filter(|v| *v > zl && *v < zh)
            .collect();
        pts.push(zl);
        pts.push(zh);
        pts.sort_by(f64::total_cmp);
        let (mut best, mut at) = (-1.0, split[i]);
        for w in pts.windows(2) {
            if w[1] - w[0] > best {
                best = w[1] - w[0];
                at = 0.5 * (w[0] + w[1]);
            }
        }
        cut[i] = at;
    }
    // Selected (value, run, column), ascending.
    let mut picked: Vec<Picked> = Vec::new();
    for (i, o) in outs.iter().enumerate() {
        for (j, &v) in o.values.iter().enumerate() {
            if v >= cut[i] && v < cut[i + 1] {
                picked.push((v, i, j));
            }
        }
    }
    picked.sort_by(|a, c| a.0.total_cmp(&c.0));
    // Interval counts against the inertia.
    for i in 1..s_count {
        let got = picked
            .iter()
            .filter(|p| p.0 > shift[i - 1] && p.0 < shift[i])
            .count();
        if got != count[i] - count[i - 1] || picked.iter().any(|p| p.0 <= shift[0]) {
            return Ok(None);
        }
    }
    // Above the last shift only the top run's converged pairs count (its guards are beyond).
    let top_sigma = shift[s_count - 1];
    let top_converged: Vec<f64> = {
        let mut above: Vec<f64> = outs[s_count - 1]
            .values
            .iter()
            .copied()
            .filter(|&v| v > top_sigma)
            .collect();
        above.sort_by(f64::total_cmp);
        above.truncate(top_need);
        above
    };
    if top_converged.len() < top_need {
        return Ok(None);
    }
    let below_top = count[s_count - 1];
    // λ_j for j ≥ below_top is top_converged[j − below_top]; choose the widest gap after λ_{k−1}.
    let lam = |j: usize| top_converged[j - below_top];
    let (mut best, mut jbest) = (-1.0, k - 1);
    for j in k - 1..k - 1 + TOP_GUARDS - 1 {
        let g = lam(j + 1) - lam(j);
        if g > best {
            best = g;
            jbest = j;
        }
    }
    let tau = 0.5 * (lam(jbest) + lam(jbest + 1));
    let Some(check) = pencil.factor(tau)? else {
        return Ok(None);
    };
    if check.negative_pivots() != jbest + 1 || picked.len() < k {
        return Ok(None);
    }
    Ok(Some(picked))
}

/// The first `k` picked pairs as one spectrum, with the runs' counters summed (basis size and
/// factor size as maxima).
fn assemble(
    picked: &[Picked],
    outs: &[RunOutput],
    runs: &[Slice<'_>],
    w: &Windows,
    k: usize,
    n: usize,
) -> Pairs {
    let mut values = Vec::with_capacity(k);
    let mut vectors = Mat::<f64>::zeros(n, k);
    for (c, &(v, i, j)) in picked.iter().take(k).enumerate() {
        values.push(v);
        vectors.col_mut(c).copy_from(outs[i].vectors.col(j));
    }
    let mut stats = SolveStats {
        slices: w.shift.len(),
        power: w.bottom_power,
        shift: w.shift[0],
        ..Default::default()
    };
    for (o, r) in outs.iter().zip(runs) {
        stats.subspace_dim = stats.subspace_dim.max(o.stats.subspace_dim);
        stats.restarts += o.stats.restarts;
        stats.operator_columns += o.stats.operator_columns;
        stats.factor_nnz = stats.factor_nnz.max(r.factor.factor_nnz());
    }
    (values, vectors, stats)
}

/// `LDLᵀ` at σ, or at σ nudged by up to 1e-6 relative when σ hits an eigenvalue (zero pivot).
fn factor_near(pencil: &ShiftedPencil, sigma: f64) -> Result<Option<LdltFactor<'_>>, EigenError> {
    for nudge in [0.0, 1e-9, -1e-8, 1e-6] {
        if let Some(f) = pencil.factor(sigma * (1.0 + nudge))? {
            return Ok(Some(f));
        }
    }
    Ok(None)
}
