//! The firmware loop: parse the `f32` model and its int8 quantisation in place, compute the query
//! shape's basis (spline taps and, for a model with a WKS block, the streamed WKS state), encode
//! the query rows with both models, match them against each model's database (`f32`: top-1 four
//! ways and top-k; int8: top-1 and top-k), compare everything with the host's expected results,
//! and report.
//!
//! The loop owns no memory: the caller passes the inputs (flash on the device) and a
//! [`Workspace`] (a `static` in the firmware's `.bss`), so the same code runs unchanged on the
//! device and in the host simulation. Nothing here allocates or needs `std`.
//!
//! # Output
//! One line per query, `q <i> target <t> code <16 hex digits> top1 <index>/<distance> topk
//! <index>/<distance>,... int8 <16 hex digits> top1 ... topk ...` ([`write_result_line`]), then
//! `result` and `int8` summary lines; when a [`Clock`] is available, `cost` lines in
//! instructions ([`Costs`]).

use core::fmt::{self, Write};

use lbssd_core::{nearest, nearest_all, top_k, Match, Model, ShapeBasis, SplineTap};

use crate::limits::{DB_LEN, EIGENPAIRS, MAX_WKS_ENERGIES, QUERIES, TOP_K};
use crate::naive::nearest_naive;
use crate::sliced::{nearest_sliced, sliced_len};

/// The results the host computed with `lbssd-core` for the same inputs.
#[derive(Clone, Copy, Debug)]
pub struct Expected<'a> {
    /// The descriptor of each query, [`QUERIES`] values.
    pub codes: &'a [u64],
    /// The nearest database entry of each query.
    pub top1: &'a [Match],
    /// The [`TOP_K`] nearest entries of each query, best first.
    pub topk: &'a [[Match; TOP_K]],
    /// The descriptor of each query under the int8 model.
    pub int8_codes: &'a [u64],
    /// The nearest entry of each int8 query in the int8 database.
    pub int8_top1: &'a [Match],
    /// The [`TOP_K`] nearest entries of each int8 query in the int8 database.
    pub int8_topk: &'a [[Match; TOP_K]],
}

/// Everything the firmware reads: on the device these all live in flash and are used in place.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    /// The `.lbssd` model file (`f32` weights).
    pub model: &'a [u8],
    /// The same model with int8 weights (format v2, [`lbssd_core::Model::quantized`]).
    pub model_int8: &'a [u8],
    /// The query shape's `s` eigenvalues (unit-area shape, ascending).
    pub eigenvalues: &'a [f32],
    /// [`QUERIES`] eigenvector rows of `s` values, row-major.
    pub rows: &'a [f32],
    /// The reference descriptors under the `f32` model, [`DB_LEN`] codes.
    pub db: &'a [u64],
    /// The reference descriptors under the int8 model, [`DB_LEN`] codes.
    pub db_int8: &'a [u64],
    /// The same descriptors bit-sliced ([`crate::sliced`]), [`sliced_len`]`(DB_LEN)` words.
    pub db_sliced: &'a [u32],
    /// The database index each query vertex truly corresponds to (for the hit count only).
    pub targets: &'a [u32],
    /// The host's results.
    pub expected: Expected<'a>,
}

/// The firmware's working memory, all of fixed size: the per-shape taps (`s` × 20 bytes), the
/// streamed WKS state (`s +` [`MAX_WKS_ENERGIES`] `f64`, used by models with a WKS block), one
/// vertex's WKS values (for timing them alone) and the per-query results.
pub struct Workspace {
    taps: [SplineTap; EIGENPAIRS],
    wks_state: [f64; EIGENPAIRS + MAX_WKS_ENERGIES],
    wks_values: [f32; MAX_WKS_ENERGIES],
    codes: [u64; QUERIES],
    int8_codes: [u64; QUERIES],
    top1: [Match; QUERIES],
    top1_naive: [Match; QUERIES],
    top1_batch: [Match; QUERIES],
    top1_sliced: [Match; QUERIES],
    topk: [[Match; TOP_K]; QUERIES],
    int8_top1: [Match; QUERIES],
    int8_topk: [[Match; TOP_K]; QUERIES],
}

// All-zero, so that a `static` workspace needs no initial image in flash and lands in `.bss`.
const NO_MATCH: Match = Match {
    distance: 0,
    index: 0,
};

impl Workspace {
    /// A zeroed workspace (a `const fn`, so a `static` of it lands in `.bss`).
    pub const fn new() -> Self {
        Workspace {
            taps: [SplineTap {
                first: 0,
                weights: [0.0; 4],
            }; EIGENPAIRS],
            wks_state: [0.0; EIGENPAIRS + MAX_WKS_ENERGIES],
            wks_values: [0.0; MAX_WKS_ENERGIES],
            codes: [0; QUERIES],
            int8_codes: [0; QUERIES],
            top1: [NO_MATCH; QUERIES],
            top1_naive: [NO_MATCH; QUERIES],
            top1_batch: [NO_MATCH; QUERIES],
            top1_sliced: [NO_MATCH; QUERIES],
            topk: [[NO_MATCH; TOP_K]; QUERIES],
            int8_top1: [NO_MATCH; QUERIES],
            int8_topk: [[NO_MATCH; TOP_K]; QUERIES],
        }
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Self::new()
    }
}

/// Size of a [`Workspace`] in bytes.
pub const WORKSPACE_BYTES: usize = core::mem::size_of::<Workspace>();

// The workspace and the minimum stack must fit the device's RAM together.
const _: () = assert!(WORKSPACE_BYTES + crate::limits::MIN_STACK_BYTES <= crate::limits::RAM_BYTES);

/// A source of instruction counts: on the device, a timer read under QEMU's `-icount shift=0`
/// (one instruction per nanosecond of virtual time).
pub trait Clock {
    /// Instructions retired since some fixed origin, or `None` when this clock cannot count.
    fn instructions(&mut self) -> Option<u64>;
}

/// A [`Clock`] that cannot count (the host simulation): every cost is reported as unknown.
pub struct NoClock;

impl Clock for NoClock {
    fn instructions(&mut self) -> Option<u64> {
        None
    }
}

/// Instruction counts of the loop's phases (`None` without a [`Clock`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Costs {
    /// `Model::from_bytes` on the flash image (header, CRC-32 of the payload, decode, validate).
    pub parse: Option<u64>,
    /// `Model::from_bytes` on the int8 model's flash image.
    pub parse_int8: Option<u64>,
    /// `Model::shape_basis_streamed` for the query shape (`s` taps, and the streamed WKS state
    /// when the model has a WKS block).
    pub taps: Option<u64>,
    /// `Model::encode_rows` with the `f32` model, per encoded vertex.
    pub encode_per_vertex: Option<u64>,
    /// `Model::encode_rows` with the int8 model, per encoded vertex.
    pub encode_int8_per_vertex: Option<u64>,
    /// The streamed WKS values alone (`WksStream::vector`), per vertex: part of both encode
    /// costs (`None` for a model without a WKS block).
    pub wks_per_vertex: Option<u64>,
    /// `lbssd_core::nearest`, per query against 1,000 descriptors.
    pub nearest_per_1000: Option<u64>,
    /// The `count_ones` baseline ([`nearest_naive`]), per query against 1,000 descriptors.
    pub naive_per_1000: Option<u64>,
    /// `lbssd_core::nearest_all` (4 queries per database pass), per query against 1,000.
    pub nearest_all_per_1000: Option<u64>,
    /// [`nearest_sliced`] on the bit-sliced database, per query against 1,000 descriptors.
    pub sliced_per_1000: Option<u64>,
    /// `lbssd_core::top_k` with `k =` [`TOP_K`], per query against 1,000 descriptors.
    pub topk_per_1000: Option<u64>,
}

/// Flash bytes of the two model files (informational; printed by [`run`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModelBytes {
    /// The `f32` model file.
    pub f32: usize,
    /// The int8 model file.
    pub int8: usize,
}

/// What one run found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outcome {
    /// Queries processed.
    pub queries: usize,
    /// Descriptors that differ from the host's.
    pub code_mismatches: usize,
    /// Top-1 results (`nearest`, the naive baseline, `nearest_all` and the bit-sliced search,
    /// counted separately) that differ from the host's.
    pub top1_mismatches: usize,
    /// Top-k lists that differ from the host's.
    pub topk_mismatches: usize,
    /// Int8 descriptors, top-1 and top-k results that differ from the host's int8 results.
    pub int8_mismatches: usize,
    /// Bits in which the int8 descriptors differ from the `f32` ones, over all queries
    /// (informational: the cost of quantising).
    pub int8_bits_changed: u32,
    /// Queries whose int8 top-1 (in the int8 database) is the query's true vertex
    /// (informational).
    pub int8_true_hits: usize,
    /// Queries whose top-1 is their true corresponding vertex (informational).
    pub true_hits: usize,
    /// Instruction counts.
    pub costs: Costs,
    /// The model files' sizes.
    pub model_bytes: ModelBytes,
}

impl Outcome {
    /// `true` when every descriptor and every match equals the host's.
    pub fn passed(&self) -> bool {
        self.queries == QUERIES
            && self.code_mismatches == 0
            && self.top1_mismatches == 0
            && self.topk_mismatches == 0
            && self.int8_mismatches == 0
    }
}

/// Why the loop could not run to the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// `lbssd-core` reported an error (bad model file, wrong dimensions, …).
    Core(lbssd_core::Error),
    /// An input does not have the size this firmware was built for; the text names it.
    InputSize(&'static str),
    /// The output channel failed.
    Output,
}

impl From<lbssd_core::Error> for Failure {
    fn from(e: lbssd_core::Error) -> Self {
        Failure::Core(e)
    }
}

impl From<fmt::Error> for Failure {
    fn from(_: fmt::Error) -> Self {
        Failure::Output
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Core(e) => write!(f, "lbssd-core: {e}"),
            Failure::InputSize(what) => write!(f, "input has the wrong size: {what}"),
            Failure::Output => f.write_str("output channel failed"),
        }
    }
}

/// One query's results under one model: its descriptor, top-1 and top-k.
#[derive(Clone, Copy, Debug)]
pub struct QueryResult<'a> {
    /// The descriptor.
    pub code: u64,
    /// The nearest database entry.
    pub top1: Match,
    /// The [`TOP_K`] nearest entries, best first.
    pub topk: &'a [Match],
}

/// Writes one result line (see the module docs): the `f32` model's results, then the int8
/// model's. The firmware prints its own results with it; the host tool `fw-expect` prints the
/// host's, so the two outputs can be compared line by line.
///
/// # Errors
/// The writer's error.
pub fn write_result_line<W: Write>(
    out: &mut W,
    query: usize,
    target: u32,
    f32: QueryResult<'_>,
    int8: QueryResult<'_>,
) -> fmt::Result {
    write!(out, "q {query} target {target}")?;
    for (name, r) in [("code", f32), ("int8", int8)] {
        write!(
            out,
            " {name} {:016x} top1 {}/{} topk",
            r.code, r.top1.index, r.top1.distance
        )?;
        for (i, m) in r.topk.iter().enumerate() {
            let sep = if i == 0 { ' ' } else { ',' };
            write!(out, "{sep}{}/{}", m.index, m.distance)?;
        }
    }
    out.write_char('\n')
}

/// Runs `f` and returns its result with the instructions it took (`None` without a clock).
fn timed<C: Clock, T>(clock: &mut C, f: impl FnOnce() -> T) -> (T, Option<u64>) {
    let t0 = clock.instructions();
    let value = f();
    let t1 = clock.instructions();
    let cost = t0.zip(t1).map(|(a, b)| b.saturating_sub(a));
    (value, cost)
}

/// `total` instructions spent on `queries` queries against a database of `db_len` entries,
/// scaled to one query against 1,000 entries (rounded to nearest).
fn per_1000(total: Option<u64>, queries: usize, db_len: usize) -> Option<u64> {
    let denom = (queries as u64).checked_mul(db_len as u64)?;
    if denom == 0 {
        return None;
    }
    total.map(|t| (t * 1000 + denom / 2) / denom)
}

fn per_item(total: Option<u64>, items: usize) -> Option<u64> {
    let n = items as u64;
    if n == 0 {
        return None;
    }
    total.map(|t| (t + n / 2) / n)
}

fn check_sizes(inputs: &Inputs<'_>) -> Result<(), Failure> {
    let e = &inputs.expected;
    let checks: [(bool, &'static str); 13] = [
        (inputs.eigenvalues.len() == EIGENPAIRS, "eigenvalues"),
        (inputs.rows.len() == QUERIES * EIGENPAIRS, "query rows"),
        (inputs.db.len() == DB_LEN, "database"),
        (inputs.db_int8.len() == DB_LEN, "int8 database"),
        (
            inputs.db_sliced.len() == sliced_len(DB_LEN),
            "sliced database",
        ),
        (inputs.targets.len() == QUERIES, "targets"),
        (e.codes.len() == QUERIES, "expected codes"),
        (e.top1.len() == QUERIES, "expected top-1"),
        (e.topk.len() == QUERIES, "expected top-k"),
        (e.int8_codes.len() == QUERIES, "expected int8 codes"),
        (e.int8_top1.len() == QUERIES, "expected int8 top-1"),
        (e.int8_topk.len() == QUERIES, "expected int8 top-k"),
        (
            inputs.model.len() >= inputs.model_int8.len(),
            "int8 model larger than the f32 model",
        ),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some((_, what)) => Err(Failure::InputSize(what)),
        None => Ok(()),
    }
}

/// The `f32` model and its int8 twin must read the same inputs: same `s`, `r`, spline table
/// and WKS block (so one shape basis serves both).
fn check_twins(model: &Model<'_>, int8: &Model<'_>) -> Result<(), Failure> {
    if model.eigenpairs() != EIGENPAIRS || model.bits() != 64 {
        return Err(Failure::InputSize(
            "model (this firmware is built for s = 300, r = 64)",
        ));
    }
    if model.wks_energies() > MAX_WKS_ENERGIES {
        return Err(Failure::InputSize(
            "model (more WKS energies than MAX_WKS_ENERGIES)",
        ));
    }
    if int8.eigenpairs() != model.eigenpairs()
        || int8.bits() != model.bits()
        || int8.spline() != model.spline()
        || int8.wks() != model.wks()
        || !int8.layers().iter().all(|l| l.weights.is_int8())
    {
        return Err(Failure::InputSize(
            "int8 model (not an int8 twin of the f32 model)",
        ));
    }
    Ok(())
}

/// Top-1 and top-k of every query code in `db`.
fn match_all(
    codes: &[u64],
    db: &[u64],
    top1: &mut [Match],
    topk: &mut [[Match; TOP_K]],
) -> Result<(), Failure> {
    for ((code, t1), tk) in codes.iter().zip(top1.iter_mut()).zip(topk.iter_mut()) {
        *t1 = nearest(code, db)?;
        let top = top_k::<u64, TOP_K>(code, db)?;
        if top.len() != TOP_K {
            return Err(Failure::InputSize("database smaller than k"));
        }
        for (s, m) in tk.iter_mut().zip(top.iter()) {
            *s = *m;
        }
    }
    Ok(())
}

/// Runs the firmware loop on `inputs` with the working memory `ws`, writing the report to `out`
/// and timing the phases with `clock`.
///
/// A mismatch is not a [`Failure`]: it is counted in the [`Outcome`] (see [`Outcome::passed`])
/// and the report marks the line with `MISMATCH`.
///
/// # Errors
/// [`Failure::InputSize`] when an input does not have this build's size; [`Failure::Core`] when
/// the model does not decode or `lbssd-core` rejects an input; [`Failure::Output`] when `out`
/// fails.
pub fn run<W: Write, C: Clock>(
    inputs: &Inputs<'_>,
    ws: &mut Workspace,
    out: &mut W,
    clock: &mut C,
) -> Result<Outcome, Failure> {
    check_sizes(inputs)?;
    let (model, parse) = timed(clock, || Model::from_bytes(inputs.model));
    let model = model?;
    let (model_int8, parse_int8) = timed(clock, || Model::from_bytes(inputs.model_int8));
    let model_int8 = model_int8?;
    writeln!(out, "model {}", model.summary())?;
    writeln!(out, "model {}", model_int8.summary())?;
    check_twins(&model, &model_int8)?;

    let (basis, taps_cost) = timed(clock, || {
        model.shape_basis_streamed(inputs.eigenvalues, &mut ws.taps, &mut ws.wks_state)
    });
    let basis: ShapeBasis<'_> = basis?;

    let (encoded, encode) = timed(clock, || {
        model.encode_rows(basis, inputs.rows, &mut ws.codes)
    });
    encoded?;
    let (encoded, encode_int8_cost) = timed(clock, || {
        model_int8.encode_rows(basis, inputs.rows, &mut ws.int8_codes)
    });
    encoded?;
    // The WKS part of both encode costs, measured alone.
    let wks_cost = match basis.wks_stream {
        Some(stream) => {
            let values = ws
                .wks_values
                .get_mut(..stream.energies())
                .ok_or(Failure::InputSize("WKS energies"))?;
            let (done, cost) = timed(clock, || -> Result<(), Failure> {
                for row in inputs.rows.chunks_exact(EIGENPAIRS) {
                    stream.vector(row, values)?;
                }
                Ok(())
            });
            done?;
            cost
        }
        None => None,
    };

    let db = inputs.db;
    let (found, nearest_cost) = timed(clock, || -> Result<(), Failure> {
        for (code, slot) in ws.codes.iter().zip(ws.top1.iter_mut()) {
            *slot = nearest(code, db)?;
        }
        Ok(())
    });
    found?;

    let (found, naive_cost) = timed(clock, || -> Result<(), Failure> {
        for (code, slot) in ws.codes.iter().zip(ws.top1_naive.iter_mut()) {
            *slot = nearest_naive(*code, db).ok_or(Failure::InputSize("empty database"))?;
        }
        Ok(())
    });
    found?;

    let sliced = inputs.db_sliced;
    let (found, sliced_cost) = timed(clock, || -> Result<(), Failure> {
        for (code, slot) in ws.codes.iter().zip(ws.top1_sliced.iter_mut()) {
            *slot = nearest_sliced(*code, sliced, db.len())
                .ok_or(Failure::InputSize("sliced database"))?;
        }
        Ok(())
    });
    found?;

    let (found, batch_cost) = timed(clock, || nearest_all(&ws.codes, db, &mut ws.top1_batch));
    found?;

    let (found, topk_cost) = timed(clock, || -> Result<(), Failure> {
        for (code, slot) in ws.codes.iter().zip(ws.topk.iter_mut()) {
            let top = top_k::<u64, TOP_K>(code, db)?;
            if top.len() != TOP_K {
                return Err(Failure::InputSize("database smaller than k"));
            }
            for (s, m) in slot.iter_mut().zip(top.iter()) {
                *s = *m;
            }
        }
        Ok(())
    });
    found?;
    match_all(
        &ws.int8_codes,
        inputs.db_int8,
        &mut ws.int8_top1,
        &mut ws.int8_topk,
    )?;

    let mut outcome = Outcome {
        queries: QUERIES,
        costs: Costs {
            parse,
            parse_int8,
            taps: taps_cost,
            encode_per_vertex: per_item(encode, QUERIES),
            encode_int8_per_vertex: per_item(encode_int8_cost, QUERIES),
            wks_per_vertex: per_item(wks_cost, QUERIES),
            nearest_per_1000: per_1000(nearest_cost, QUERIES, db.len()),
            naive_per_1000: per_1000(naive_cost, QUERIES, db.len()),
            nearest_all_per_1000: per_1000(batch_cost, QUERIES, db.len()),
            sliced_per_1000: per_1000(sliced_cost, QUERIES, db.len()),
            topk_per_1000: per_1000(topk_cost, QUERIES, db.len()),
        },
        model_bytes: ModelBytes {
            f32: inputs.model.len(),
            int8: inputs.model_int8.len(),
        },
        ..Outcome::default()
    };
    let exp = &inputs.expected;
    for q in 0..QUERIES {
        let (Some(&code), Some(&top1), Some(topk), Some(&target)) = (
            ws.codes.get(q),
            ws.top1.get(q),
            ws.topk.get(q),
            inputs.targets.get(q),
        ) else {
            return Err(Failure::InputSize("queries"));
        };
        let code_ok = exp.codes.get(q) == Some(&code);
        let top1_bad = [
            ws.top1.get(q),
            ws.top1_naive.get(q),
            ws.top1_batch.get(q),
            ws.top1_sliced.get(q),
        ]
        .iter()
        .filter(|m| m.copied() != exp.top1.get(q).copied())
        .count();
        let topk_ok = exp.topk.get(q) == Some(topk);
        let (Some(&int8), Some(&int8_top1), Some(int8_topk)) = (
            ws.int8_codes.get(q),
            ws.int8_top1.get(q),
            ws.int8_topk.get(q),
        ) else {
            return Err(Failure::InputSize("queries"));
        };
        let int8_ok = exp.int8_codes.get(q) == Some(&int8)
            && exp.int8_top1.get(q) == Some(&int8_top1)
            && exp.int8_topk.get(q) == Some(int8_topk);
        outcome.int8_mismatches += usize::from(!int8_ok);
        outcome.int8_bits_changed += (int8 ^ code).count_ones();
        outcome.int8_true_hits += usize::from(int8_top1.index == target);
        outcome.code_mismatches += usize::from(!code_ok);
        outcome.top1_mismatches += top1_bad;
        outcome.topk_mismatches += usize::from(!topk_ok);
        outcome.true_hits += usize::from(top1.index == target);
        write_result_line(
            out,
            q,
            target,
            QueryResult { code, top1, topk },
            QueryResult {
                code: int8,
                top1: int8_top1,
                topk: int8_topk,
            },
        )?;
        if !code_ok || top1_bad > 0 || !topk_ok || !int8_ok {
            writeln!(
                out,
                "MISMATCH q {q}: code {} top1 {} topk {} int8 {}",
                ok(code_ok),
                ok(top1_bad == 0),
                ok(topk_ok),
                ok(int8_ok)
            )?;
        }
    }
    writeln!(
        out,
        "result {} queries, {} code mismatches, {} top-1 mismatches, {} top-k mismatches, \
         true top-1 {}/{}: {}",
        outcome.queries,
        outcome.code_mismatches,
        outcome.top1_mismatches,
        outcome.topk_mismatches,
        outcome.true_hits,
        outcome.queries,
        if outcome.passed() { "PASS" } else { "FAIL" }
    )?;
    let bits = QUERIES as u32 * 64;
    writeln!(
        out,
        "int8 {} queries differ from the host's int8 results; {} of {} bits differ from f32 \
         ({}.{:02} %); true top-1 {}/{} (f32 {}/{}); model {} B (f32 {} B)",
        outcome.int8_mismatches,
        outcome.int8_bits_changed,
        bits,
        outcome.int8_bits_changed * 100 / bits,
        (outcome.int8_bits_changed * 10_000 / bits) % 100,
        outcome.int8_true_hits,
        outcome.queries,
        outcome.true_hits,
        outcome.queries,
        outcome.model_bytes.int8,
        outcome.model_bytes.f32
    )?;
    write_costs(out, &outcome.costs)?;
    Ok(outcome)
}

fn ok(good: bool) -> &'static str {
    if good {
        "ok"
    } else {
        "DIFFERS"
    }
}

/// Writes the `cost` lines (nothing when no cost is known).
///
/// # Errors
/// The writer's error.
pub fn write_costs<W: Write>(out: &mut W, c: &Costs) -> fmt::Result {
    let rows: [(&str, Option<u64>); 11] = [
        ("model parse (Model::from_bytes, CRC + validate)", c.parse),
        ("int8 model parse (Model::from_bytes)", c.parse_int8),
        (
            "shape basis for s = 300 (Model::shape_basis_streamed)",
            c.taps,
        ),
        ("encode, per vertex (f32 weights)", c.encode_per_vertex),
        (
            "encode, per vertex (int8 weights)",
            c.encode_int8_per_vertex,
        ),
        (
            "of which streamed WKS, per vertex (WksStream::vector)",
            c.wks_per_vertex,
        ),
        (
            "top-1 per 1000 matches, lbssd_core::nearest",
            c.nearest_per_1000,
        ),
        ("top-1 per 1000 matches, naive count_ones", c.naive_per_1000),
        (
            "top-1 per 1000 matches, lbssd_core::nearest_all",
            c.nearest_all_per_1000,
        ),
        (
            "top-1 per 1000 matches, bit-sliced (sliced::nearest_sliced)",
            c.sliced_per_1000,
        ),
        ("top-5 per 1000 matches, lbssd_core::top_k", c.topk_per_1000),
    ];
    for (name, value) in rows {
        if let Some(v) = value {
            writeln!(out, "cost {v:>9} instructions: {name}")?;
        }
    }
    Ok(())
}
