//! `lbssd bench match`: all-pairs Hamming matching of random codes (`n` queries against `n`
//! database codes) with [`crate::encoding::fastmatch`], next to `faiss.IndexBinaryFlat` on the very same
//! codes in the same run (through `scripts/bench_match.py` in a Python with `faiss-cpu`), and
//! next to `lbssd_core`'s portable matcher for the smallest size.
//!
//! Every row checks that lbssd and FAISS return the same `k` distances for every query (FAISS
//! may order equal distances differently, so indices are not compared), and for the smallest
//! size that the fast matcher equals `lbssd_core` exactly (indices included).
//!
//! **Backends** (`--backend`): each listed matching backend gets its own rows, and FAISS runs at
//! the same instruction-set level in those rows ([`faiss_level`]: `FAISS_SIMD_LEVEL`, read by
//! faiss-cpu 1.12 and later, whose one library dispatches at run time; `FAISS_OPT_LEVEL` for the
//! older wheels with one library per level), which the peer reports back and the table shows.
//! The report names the CPU ([`crate::encoding::isa::describe`]).
//!
//! **Popcount limit:** one 64-bit `POPCNT` per cycle per core, i.e. `f · threads · 64 / r`
//! comparisons/s for `r`-bit codes at clock `f` ([`super::clock::measured_hz`]). SIMD popcount
//! instructions (AVX-512 `VPOPCNTQ` counts 8 words per instruction) can go past it.

use super::{best_of, si, BenchError, Record, Table};
use crate::encoding::fastmatch::{self, Backend, FastCode};
use lbssd_core::{Code, Match};
use std::path::{Path, PathBuf};
use std::process::Command;

/// What `lbssd bench match` runs.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchOptions {
    /// Square problem sizes `n` (`n` queries × `n` database codes).
    pub sizes: Vec<usize>,
    /// Code widths (16, 32 or 64).
    pub bits: Vec<usize>,
    /// Neighbours per query (1 = top-1).
    pub ks: Vec<usize>,
    /// Thread counts (0 = one per core).
    pub threads: Vec<usize>,
    /// Matching backends, each measured in its own rows (FAISS at the same level, see
    /// [`faiss_level`]).
    pub backends: Vec<Backend>,
    /// Timed runs per figure (the best is kept).
    pub repeat: usize,
    /// A Python with `faiss-cpu` to run the peer; `None` skips it.
    pub python: Option<PathBuf>,
    /// The peer script (`scripts/bench_match.py`).
    pub script: PathBuf,
    /// Seed of the random codes.
    pub seed: u64,
}

impl Default for MatchOptions {
    fn default() -> Self {
        MatchOptions {
            sizes: vec![10_000, 50_000],
            bits: vec![16, 32, 64],
            ks: vec![1, 10],
            threads: vec![1, 0],
            backends: vec![Backend::detect()],
            repeat: 3,
            python: None,
            script: PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../scripts/bench_match.py"
            )),
            seed: 8,
        }
    }
}

/// `n` random codes (uniform bits) from `seed`.
pub fn random_codes<C: Code>(seed: u64, n: usize) -> Vec<C> {
    let mut rng = lbssd_core::SplitMix64(seed);
    (0..n)
        .map(|_| {
            let mut bytes = [0u8; 32];
            for w in bytes.chunks_exact_mut(8) {
                w.copy_from_slice(&rng.next_u64().to_le_bytes());
            }
            C::read_le(&bytes).unwrap_or(C::ZERO)
        })
        .collect()
}

/// The FAISS peer's result for one case.
struct Peer {
    seconds: f64,
    version: String,
    /// The SIMD level FAISS ran at (`faiss.SIMDConfig`), or `default` for a FAISS without it.
    level: String,
    distances: Vec<u32>,
}

/// One FAISS run: the codes' files, the case, and where the distances go.
struct PeerCase<'a> {
    files: (&'a Path, &'a Path),
    bits: usize,
    k: usize,
    threads: usize,
    repeat: usize,
    /// `FAISS_SIMD_LEVEL` (faiss-cpu ≥ 1.12, run-time dispatch) and `FAISS_OPT_LEVEL` (older
    /// wheels with one library per level) for the peer; `None` leaves FAISS to pick.
    level: Option<&'static str>,
    out: &'a Path,
}

/// The FAISS instruction-set level that matches a backend (like-for-like rows): `None` (FAISS's
/// own choice, its widest on this CPU) for AVX-512, `AVX2`, `NONE` for the portable loop,
/// `ARM_NEON`.
pub fn faiss_level(backend: Backend) -> Option<&'static str> {
    match backend {
        Backend::Avx512 => None,
        Backend::Avx2 => Some("AVX2"),
        Backend::Portable => Some("NONE"),
        Backend::Neon => Some("ARM_NEON"),
    }
}

fn run_peer(python: &Path, script: &Path, c: &PeerCase<'_>) -> Result<Peer, BenchError> {
    let out = c.out;
    let mut cmd = Command::new(python);
    cmd.arg(script)
        .arg(c.files.0)
        .arg(c.files.1)
        .args([c.bits, c.k, c.threads, c.repeat].map(|v| v.to_string()))
        .arg(out)
        .env_remove("FAISS_SIMD_LEVEL")
        .env_remove("FAISS_OPT_LEVEL");
    if let Some(level) = c.level {
        // The legacy loader's names: AVX2, or the generic library for anything else.
        let opt = if level == "AVX2" { "AVX2" } else { "generic" };
        cmd.env("FAISS_SIMD_LEVEL", level)
            .env("FAISS_OPT_LEVEL", opt);
    }
    let output = cmd.output().map_err(BenchError::io(python))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        return Err(BenchError::Peer(format!(
            "{} {} failed ({}): {}",
            python.display(),
            script.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    let field = |name: &str| {
        stdout
            .split_whitespace()
            .find_map(|w| w.strip_prefix(name))
            .map(str::to_string)
            .ok_or_else(|| BenchError::Peer(format!("no {name} in {stdout:?}")))
    };
    let seconds = field("faiss_seconds=")?
        .parse()
        .map_err(|e| BenchError::Peer(format!("faiss_seconds: {e}")))?;
    let version = field("faiss_version=")?;
    let level = field("faiss_level=").unwrap_or_else(|_| "default".into());
    if let Some(want) = c.level {
        if level != want {
            return Err(BenchError::Peer(format!(
                "FAISS ran at SIMD level {level}, not the {want} asked for"
            )));
        }
    }
    let bytes = std::fs::read(out).map_err(BenchError::io(out))?;
    let distances = bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(Peer {
        seconds,
        version,
        level,
        distances,
    })
}

/// Runs the benchmark; returns the Markdown report and the records. `log` gets progress lines.
///
/// # Errors
/// [`BenchError`] for a failing peer, file or thread pool, or a backend this CPU cannot run.
pub fn run(
    opts: &MatchOptions,
    log: &mut dyn FnMut(&str),
) -> Result<(String, Vec<Record>), BenchError> {
    for b in &opts.backends {
        if !b.is_supported() {
            return Err(BenchError::Usage(format!(
                "--backend {}: this CPU cannot run it",
                b.name()
            )));
        }
    }
    let measured = super::clock::measured_hz(5);
    let nominal = super::clock::nominal_hz();
    // The larger of the two: a busy machine lowers the measured figure, and a lower clock would
    // overstate the fraction of the limit.
    let hz = match (measured, nominal) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    let tmp = std::env::temp_dir().join(format!("lbssd-bench-match-{}", std::process::id()));
    // The codes handed to the Python peer; removed on every exit path (see ScratchDir).
    let _scratch = match opts.python {
        Some(_) => {
            Some(crate::formats::atomic::ScratchDir::create(&tmp).map_err(BenchError::io(&tmp))?)
        }
        None => None,
    };
    let mut table = Table::new(&[
        "n × n",
        "bits",
        "k",
        "threads",
        "backend",
        "lbssd (s)",
        "lbssd comparisons/s",
        "of popcount limit",
        "vs 1st thread count",
        "FAISS level",
        "FAISS (s)",
        "FAISS comparisons/s",
        "lbssd / FAISS",
        "same distances",
    ]);
    let mut records = Vec::new();
    let mut core_lines = Vec::new();
    let mut faiss_version = None;
    let smallest = opts.sizes.iter().copied().min().unwrap_or(0);
    for &n in &opts.sizes {
        for &bits in &opts.bits {
            crate::geometry::interrupt::check()?;
            let ctx = Ctx {
                opts,
                n,
                bits,
                hz,
                tmp: &tmp,
                check_core: n == smallest,
            };
            let r = match bits {
                16 => run_width::<u16>(&ctx, log)?,
                32 => run_width::<u32>(&ctx, log)?,
                64 => run_width::<u64>(&ctx, log)?,
                _ => {
                    return Err(BenchError::Usage(format!(
                        "--bits {bits}: the matching benchmark runs 16, 32 or 64"
                    )))
                }
            };
            for row in r.rows {
                table.row(row);
            }
            records.extend(r.records);
            core_lines.extend(r.core_lines);
            faiss_version = faiss_version.or(r.faiss_version);
        }
    }
    let names: Vec<&str> = opts.backends.iter().map(|b| b.name()).collect();
    let mut md = format!(
        "All-pairs Hamming matching of uniform random codes, backends {}; best of {} runs.\n\n",
        names.join(", "),
        opts.repeat
    );
    md.push_str(&table.markdown());
    md.push('\n');
    for l in core_lines {
        md.push_str(&l);
        md.push('\n');
    }
    md.push_str(&format!(
        "Popcount limit: one 64-bit popcount per cycle per core at {} (the larger of the clock \
         measured with a dependent-add loop, {}, and the nominal clock in /proc/cpuinfo, {}).\n",
        hz.map_or("n/a".into(), |h| format!("{:.2} GHz", h / 1e9)),
        measured.map_or("n/a".into(), |h| format!("{:.2} GHz", h / 1e9)),
        nominal.map_or("n/a".into(), |h| format!("{:.2} GHz", h / 1e9)),
    ));
    match (&opts.python, faiss_version) {
        (Some(_), Some(v)) => md.push_str(&format!(
            "FAISS {v} (faiss-cpu), IndexBinaryFlat; its SIMD level per row (FAISS_SIMD_LEVEL; \
             `auto:` = FAISS's own choice on this CPU).\n"
        )),
        _ => md.push_str("FAISS not run (no --python given).\n"),
    }
    md.push_str(&format!(
        "CPU: {}; lbssd commit {}.\n",
        crate::encoding::isa::describe(),
        crate::evaluation::report::COMMIT
    ));
    md.push_str(&format!("{}.\n", super::load_line()));
    Ok((md, records))
}

struct Ctx<'a> {
    opts: &'a MatchOptions,
    n: usize,
    bits: usize,
    hz: Option<f64>,
    tmp: &'a Path,
    check_core: bool,
}

struct WidthResult {
    rows: Vec<Vec<String>>,
    records: Vec<Record>,
    core_lines: Vec<String>,
    faiss_version: Option<String>,
}

fn run_width<C: FastCode>(
    ctx: &Ctx<'_>,
    log: &mut dyn FnMut(&str),
) -> Result<WidthResult, BenchError> {
    let (n, bits, opts) = (ctx.n, ctx.bits, ctx.opts);
    let queries: Vec<C> = random_codes(opts.seed ^ (bits as u64) << 32 ^ n as u64, n);
    let db: Vec<C> = random_codes(
        opts.seed.wrapping_mul(31) ^ (bits as u64) ^ (n as u64) << 8,
        n,
    );
    let files = (
        ctx.tmp.join(format!("q{n}_{bits}.bin")),
        ctx.tmp.join(format!("db{n}_{bits}.bin")),
    );
    if opts.python.is_some() {
        for (codes, path) in [(&queries, &files.0), (&db, &files.1)] {
            let mut buf = vec![0u8; codes.len() * C::BYTES];
            lbssd_core::write_codes(codes, &mut buf)?;
            std::fs::write(path, &buf).map_err(BenchError::io(path))?;
        }
    }
    let comparisons = (n as f64) * (n as f64);
    let mut out = WidthResult {
        rows: Vec::new(),
        records: Vec::new(),
        core_lines: Vec::new(),
        faiss_version: None,
    };
    for &k in &opts.ks {
        // lbssd_core's results for this case (smallest size, k = 1 or 10): timed once, compared
        // with every backend's.
        let core = (ctx.check_core && (k == 1 || k == 10)).then(|| {
            let load = super::load_average()[0];
            let (secs, want) = core_results(&queries, &db, k);
            (secs, want, load)
        });
        if let Some((csecs, _, load)) = &core {
            out.records.push(Record {
                section: "match",
                case: format!("top{k} {n}x{n} {bits}bit"),
                implementation: "lbssd-core".into(),
                threads: 1,
                seconds: *csecs,
                rate: comparisons / csecs,
                unit: "comparisons/s",
                note: "portable no_std matcher, one thread".into(),
                load: *load,
            });
        }
        for &backend in &opts.backends {
            // The rate at the first thread count: the scaling column's reference.
            let mut first_rate = None;
            for &threads in &opts.threads {
                let t = if threads == 0 {
                    super::num_cores()
                } else {
                    threads
                };
                log(&format!(
                    "match: {n} x {n}, {bits} bits, k = {k}, {t} threads, {}",
                    backend.name()
                ));
                let load = super::load_average()[0];
                let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
                let (secs, matches) = pool.install(|| {
                    best_of(opts.repeat, || {
                        if k == 1 {
                            fastmatch::nearest_all_with(backend, &queries, &db).map(|m| (m, 1))
                        } else {
                            fastmatch::top_k_all_with(backend, &queries, &db, k)
                        }
                    })
                });
                let (matches, kk) = matches?;
                let rate = comparisons / secs;
                let limit = ctx.hz.map(|h| h * t as f64 * 64.0 / bits as f64);
                let frac = limit.map_or("n/a".into(), |l| format!("{:.2}", rate / l));
                let case = format!("top{k} {n}x{n} {bits}bit");
                out.records.push(Record {
                    section: "match",
                    case: case.clone(),
                    implementation: format!("lbssd-{}", backend.name()),
                    threads: t,
                    seconds: secs,
                    rate,
                    unit: "comparisons/s",
                    note: format!("fraction of popcount limit {frac}"),
                    load,
                });
                let mut faiss_cells = vec!["–".to_string(); 5];
                if let Some(py) = &opts.python {
                    let dist_file = ctx.tmp.join(format!("d{n}_{bits}_{k}_{t}.bin"));
                    let load = super::load_average()[0];
                    let level = faiss_level(backend);
                    let peer = run_peer(
                        py,
                        &opts.script,
                        &PeerCase {
                            files: (&files.0, &files.1),
                            bits,
                            k,
                            threads: t,
                            repeat: opts.repeat,
                            level,
                            out: &dist_file,
                        },
                    )?;
                    let ours: Vec<u32> = matches.iter().map(|m| m.distance).collect();
                    let same = peer.distances.len() == ours.len()
                        && peer.distances.iter().zip(&ours).all(|(a, b)| a == b);
                    let differing = if peer.distances.len() == ours.len() {
                        peer.distances
                            .chunks(kk)
                            .zip(ours.chunks(kk))
                            .filter(|(a, b)| a != b)
                            .count()
                    } else {
                        n
                    };
                    let frate = comparisons / peer.seconds;
                    let shown_level = match level {
                        Some(_) => peer.level.clone(),
                        None => format!("auto: {}", peer.level),
                    };
                    faiss_cells = vec![
                        shown_level,
                        format!("{:.4}", peer.seconds),
                        si(frate),
                        format!("{:.1}×", rate / frate),
                        if same {
                            "yes".into()
                        } else {
                            format!("**no** ({differing} queries differ)")
                        },
                    ];
                    out.records.push(Record {
                        section: "match",
                        case,
                        implementation: format!("faiss-{}", peer.level.to_lowercase()),
                        threads: t,
                        seconds: peer.seconds,
                        rate: frate,
                        unit: "comparisons/s",
                        note: format!(
                            "faiss-cpu {}; vs lbssd-{}: lbssd/faiss {:.2}; same distances {same}",
                            peer.version,
                            backend.name(),
                            rate / frate
                        ),
                        load,
                    });
                    out.faiss_version = Some(peer.version);
                    std::fs::remove_file(&dist_file).ok();
                }
                let first = first_rate.is_none();
                let mut row = vec![
                    format!("{n} × {n}"),
                    bits.to_string(),
                    k.to_string(),
                    t.to_string(),
                    backend.name().to_string(),
                    format!("{secs:.4}"),
                    si(rate),
                    frac,
                    format!("{:.2}×", rate / *first_rate.get_or_insert(rate)),
                ];
                row.extend(faiss_cells);
                out.rows.push(row);
                if let Some((csecs, want, _)) = &core {
                    let same = *want == matches;
                    if first || !same {
                        out.core_lines.push(format!(
                            "lbssd_core (portable, one thread) top-{k}, {n} × {n}, {bits} bits: \
                             {csecs:.3} s ({} comparisons/s); the {} backend on {t} thread(s) is \
                             {:.1}× faster, identical results: {}.",
                            si(comparisons / csecs),
                            backend.name(),
                            csecs / secs,
                            if same { "yes" } else { "**NO**" }
                        ));
                        if !same {
                            return Err(BenchError::Peer(format!(
                                "the {} backend differs from lbssd_core at {n} x {n}, {bits} bits, \
                                 k = {k}",
                                backend.name()
                            )));
                        }
                    }
                }
            }
        }
    }
    for f in [&files.0, &files.1] {
        std::fs::remove_file(f).ok();
    }
    Ok(out)
}

/// Times `lbssd_core` (one thread, per query) and returns its results (`k` per query, `k` = 1
/// or 10).
fn core_results<C: FastCode>(queries: &[C], db: &[C], k: usize) -> (f64, Vec<Match>) {
    let t = std::time::Instant::now();
    let want: Vec<Match> = if k == 1 {
        let mut out = vec![Match::default(); queries.len()];
        match lbssd_core::nearest_all(queries, db, &mut out) {
            Ok(()) => out,
            Err(_) => Vec::new(),
        }
    } else {
        queries
            .iter()
            .flat_map(|q| lbssd_core::top_k::<C, 10>(q, db).unwrap_or_default())
            .collect()
    };
    (t.elapsed().as_secs_f64(), want)
}
