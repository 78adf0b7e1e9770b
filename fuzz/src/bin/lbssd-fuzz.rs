//! `lbssd-fuzz`: the stable fuzz harness.
//!
//! ```text
//! lbssd-fuzz list                                  targets
//! lbssd-fuzz seed-corpus [--check]                 (re)write fuzz/corpus/<target>/ (or check it is current)
//! lbssd-fuzz replay [TARGET…]                      every corpus and regression input once
//! lbssd-fuzz mutate [--seed S] [--iterations N] [--seconds T] [TARGET…]
//! lbssd-fuzz check                                 the regression run of tests/run.sh: replay and
//!                                                  a fixed-seed mutation run of every target
//! lbssd-fuzz run TARGET FILE…                      one target on given files (crash reproduction)
//! ```
//!
//! Exit status: 0 clean, 1 a target panicked (inputs saved to `fuzz/artifacts/<target>/`),
//! 2 usage error.

use lbssd_fuzz::harness::{self, Outcome};
use lbssd_fuzz::{seeds, target, Target, TARGETS};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// Mutants per target in `check`: about 20 s for all eight targets on one core (dev profile).
const CHECK_ITERATIONS: u64 = 150_000;
const CHECK_SEED: u64 = 0x1b55d;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(cmd) = args.first() else {
        eprintln!("usage: lbssd-fuzz list|seed-corpus|replay|mutate|check|run …");
        return ExitCode::from(2);
    };
    let rest = &args[1..];
    match cmd.as_str() {
        "list" => {
            for t in TARGETS {
                println!("{}", t.name);
            }
            ExitCode::SUCCESS
        }
        "seed-corpus" => seed_corpus(rest.iter().any(|a| a == "--check")),
        "replay" => match chosen(rest) {
            Ok(ts) => finish(ts.into_iter().map(|t| {
                let c = harness::corpus_of(t).unwrap_or_default();
                (t, harness::replay(t, &c))
            })),
            Err(e) => usage(&e),
        },
        "mutate" => mutate(rest),
        "check" => finish(TARGETS.iter().flat_map(|t| {
            let c = harness::corpus_of(t).unwrap_or_default();
            let r = harness::replay(t, &c);
            let m = harness::mutate(t, &c, CHECK_SEED, CHECK_ITERATIONS, None);
            [(t, r), (t, m)]
        })),
        "run" => {
            let Some(t) = rest.first().and_then(|n| target(n)) else {
                return usage("run TARGET FILE…");
            };
            let mut bad = false;
            for f in &rest[1..] {
                let input = match std::fs::read(f) {
                    Ok(b) => b,
                    Err(e) => return usage(&format!("{f}: {e}")),
                };
                match harness::run_one(t, &input) {
                    None => println!("{f}: ok"),
                    Some(m) => {
                        println!("{f}: PANIC {m}");
                        bad = true;
                    }
                }
            }
            if bad {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            }
        }
        other => usage(&format!("unknown command {other:?}")),
    }
}

fn usage(msg: &str) -> ExitCode {
    eprintln!("lbssd-fuzz: {msg}");
    ExitCode::from(2)
}

/// The targets named in `args` (all when none is named); flags and their values are skipped.
fn chosen(args: &[String]) -> Result<Vec<&'static Target>, String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
            continue;
        }
        if a.starts_with("--") {
            skip = true;
            continue;
        }
        out.push(target(a).ok_or_else(|| format!("unknown target {a:?}"))?);
    }
    if out.is_empty() {
        out = TARGETS.iter().collect();
    }
    Ok(out)
}

fn flag(args: &[String], name: &str) -> Option<u64> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

fn mutate(args: &[String]) -> ExitCode {
    let seed = flag(args, "--seed").unwrap_or(CHECK_SEED);
    let iterations = flag(args, "--iterations").unwrap_or(u64::MAX);
    let budget = flag(args, "--seconds").map(Duration::from_secs);
    if iterations == u64::MAX && budget.is_none() {
        return usage("mutate needs --iterations N or --seconds T");
    }
    match chosen(args) {
        Ok(ts) => finish(ts.into_iter().map(|t| {
            let c = harness::corpus_of(t).unwrap_or_default();
            (t, harness::mutate(t, &c, seed, iterations, budget))
        })),
        Err(e) => usage(&e),
    }
}

/// Prints one line per run, saves crash inputs, and returns the exit status.
fn finish<'a>(runs: impl Iterator<Item = (&'a Target, Outcome)>) -> ExitCode {
    let mut crashed = false;
    let mut total = 0;
    for (t, o) in runs {
        total += o.executions;
        println!(
            "{:<10} {:>9} execs  {:>7.2} s  {:>9.0} execs/s  {} crashes",
            t.name,
            o.executions,
            o.elapsed.as_secs_f64(),
            o.executions as f64 / o.elapsed.as_secs_f64().max(1e-9),
            o.crashes.len()
        );
        for c in &o.crashes {
            crashed = true;
            let dir = harness::fuzz_dir().join("artifacts").join(c.target);
            let name = format!("crash-{:016x}", lbssd_fuzz_hash(&c.input));
            let _ = std::fs::create_dir_all(&dir);
            let path = dir.join(name);
            let _ = std::fs::write(&path, &c.input);
            println!("  PANIC {}  (input saved to {})", c.message, path.display());
        }
    }
    println!(
        "{total} executions, {}",
        if crashed { "CRASHES" } else { "no crashes" }
    );
    if crashed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn lbssd_fuzz_hash(b: &[u8]) -> u64 {
    // FNV-1a: a stable name for a crash input.
    b.iter().fold(0xcbf2_9ce4_8422_2325, |h, &x| {
        (h ^ u64::from(x)).wrapping_mul(0x100_0000_01b3)
    })
}

/// Writes the generated seed corpus to `fuzz/corpus/<target>/`, or with `check` verifies the
/// folder holds exactly those files.
fn seed_corpus(check: bool) -> ExitCode {
    let root = harness::fuzz_dir().join("corpus");
    let mut stale = Vec::new();
    for t in TARGETS {
        let dir = root.join(t.name);
        for (name, bytes) in seeds::seeds(t.name) {
            let p = dir.join(&name);
            if check {
                if std::fs::read(&p).ok().as_deref() != Some(&bytes[..]) {
                    stale.push(p);
                }
            } else if let Err(e) = write(&p, &bytes) {
                eprintln!("lbssd-fuzz: {}: {e}", p.display());
                return ExitCode::FAILURE;
            }
        }
    }
    if !stale.is_empty() {
        for p in &stale {
            eprintln!("lbssd-fuzz: seed {} is missing or stale", p.display());
        }
        eprintln!(
            "lbssd-fuzz: run `cargo run -p lbssd-fuzz -- seed-corpus` and commit fuzz/corpus"
        );
        return ExitCode::FAILURE;
    }
    if !check {
        println!("wrote the seed corpus to {}", root.display());
    }
    ExitCode::SUCCESS
}

fn write(p: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d)?;
    }
    lbssd_trainer::formats::atomic::write_bytes_atomic(p, bytes)
}
