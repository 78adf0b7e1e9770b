//! `run_benchmark` with several seeds (`lbssd eval --seeds N`) on small procedural shapes:
//! every randomised method is fitted once per seed, seed 1's results are the single-seed run's,
//! the reported means are the means of the per-seed rows, and the report carries both.
//! Deterministic (fixed seeds).

use lbssd_trainer::evaluation::methods::MethodKind;
use lbssd_trainer::evaluation::pair::PairResult;
use lbssd_trainer::evaluation::prepare::prepare;
use lbssd_trainer::evaluation::report::{summarise, summarise_per_seed, write_report};
use lbssd_trainer::evaluation::runner::{run_benchmark, Plan};
use lbssd_trainer::evaluation::ExperimentError;
use lbssd_trainer::geometry::shapes::worm::{worm, WormParams};
use lbssd_trainer::geometry::spectrum::PreparedShape;
use lbssd_trainer::learning::recipe::TrainConfig;

fn shapes() -> Vec<PreparedShape> {
    let params = WormParams {
        rings: 30,
        around: 12,
        cap_rings: 3,
        ..WormParams::default()
    };
    (0..5)
        .map(|p| {
            prepare(
                &format!("worm{p}"),
                "worm",
                worm(&params, p, 11),
                30,
                None,
                1,
            )
            .unwrap()
        })
        .collect()
}

fn config() -> TrainConfig {
    TrainConfig {
        eigenpairs: 30,
        bases: 16,
        references: 60,
        pairs: 12_000,
        epochs: 1,
        batch: 1024,
        wks_energies: 20,
        ..TrainConfig::default_recipe(16)
    }
}

const METHODS: [MethodKind; 3] = [MethodKind::Lbssd, MethodKind::WksLsh, MethodKind::Wks];

fn run(shapes: &[PreparedShape], seeds: usize) -> Result<Vec<PairResult>, ExperimentError> {
    let (train, test) = shapes.split_at(3);
    let plan = Plan {
        train,
        test,
        pairs: &[(0, 1), (1, 0)],
        methods: &METHODS,
        bits: &[16],
        cfg: &config(),
        seeds,
        samples: 60,
        maps: None,
    };
    run_benchmark(&plan, &mut |_| {}, &mut |_| {}).map(|b| b.results)
}

/// Everything but the timing.
fn same(a: &PairResult, b: &PairResult) -> bool {
    a.method == b.method
        && a.bits == b.bits
        && a.pair == b.pair
        && a.cmc == b.cmc
        && a.cmc_curve == b.cmc_curve
        && a.errors == b.errors
        && a.fig5 == b.fig5
        && a.fig5_lowest_index == b.fig5_lowest_index
        && a.seed == b.seed
}

#[test]
fn two_seeds_give_per_seed_rows_whose_mean_is_reported_and_seed_one_is_the_single_run() {
    let shapes = shapes();
    let one = run(&shapes, 1).unwrap();
    let two = run(&shapes, 2).unwrap();
    // 2 binary methods × 2 seeds × 2 pairs, plus the deterministic WKS once (2 pairs).
    assert_eq!(one.len(), 3 * 2);
    assert_eq!(two.len(), 2 * 2 * 2 + 2);
    for r in &two {
        match r.method {
            MethodKind::Wks => assert_eq!(r.seed, None),
            _ => assert!(matches!(r.seed, Some(1 | 2)), "{:?}", r.seed),
        }
    }
    // Seed 1's rows (and the deterministic method's) equal the single-seed run's, in order.
    let first: Vec<&PairResult> = two.iter().filter(|r| r.seed != Some(2)).collect();
    assert_eq!(first.len(), one.len());
    for (a, b) in first.iter().zip(&one) {
        assert!(same(a, b), "{a:?}\nvs\n{b:?}");
    }
    // Seed 2 is another model: its codes, hence some result, differ (for LBSSD and the LSH).
    for m in [MethodKind::Lbssd, MethodKind::WksLsh] {
        let of = |s| {
            two.iter()
                .filter(|r| r.method == m && r.seed == Some(s))
                .map(|r| r.cmc_curve.clone())
                .collect::<Vec<_>>()
        };
        assert_ne!(of(1), of(2), "{m:?}: seeds 1 and 2 gave identical results");
    }
    // Per-seed rows: one per seed of each randomised method, one for WKS.
    let per_seed = summarise_per_seed(&two);
    assert_eq!(per_seed.len(), 5);
    let means = summarise(&two);
    assert_eq!(means.len(), 3);
    for m in &means {
        let rows: Vec<_> = per_seed
            .iter()
            .filter(|s| s.method == m.method && s.bits == m.bits)
            .collect();
        let expect_seeds: Vec<u64> = if m.method.is_binary() {
            vec![1, 2]
        } else {
            vec![]
        };
        assert_eq!(m.seeds, expect_seeds);
        assert_eq!(m.pairs, 2, "pairs counts test pairs, not seed × pair rows");
        let n = rows.len() as f64;
        let fig5 = rows.iter().map(|s| s.fig5).sum::<f64>() / n;
        assert!((m.fig5 - fig5).abs() < 1e-12, "{} vs {fig5}", m.fig5);
        for k in 0..m.cmc.len() {
            let c = rows.iter().map(|s| s.cmc[k]).sum::<f64>() / n;
            assert!((m.cmc[k] - c).abs() < 1e-12);
        }
        // And straight from the pair rows: the mean over all (seed, pair) rows.
        let raw: Vec<&PairResult> = two
            .iter()
            .filter(|r| r.method == m.method && r.bits == m.bits)
            .collect();
        let hit1 = raw.iter().map(|r| r.cmc[2]).sum::<f64>() / raw.len() as f64;
        assert!((m.cmc[2] - hit1).abs() < 1e-12);
    }
    // A single-seed summary equals its one per-seed row.
    assert_eq!(summarise(&one), summarise_per_seed(&one));

    // The report: seeds CSV with per-seed and mean rows, min–max table in the markdown.
    let dir = std::env::temp_dir().join(format!("lbssd-seeds-{}", std::process::id()));
    let files = write_report(&dir, "w", "Worms", "", &two).unwrap();
    assert_eq!(
        files.paths.len(),
        6,
        "pairs, summary, seeds CSV, 2 SVGs, markdown"
    );
    let csv = std::fs::read_to_string(dir.join("w_seeds.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("method,bits,seed,pairs,bytes_per_vertex,hit_at_0pct"));
    let lbssd: Vec<&str> = lines
        .iter()
        .copied()
        .filter(|l| l.starts_with("lbssd,16,"))
        .collect();
    assert_eq!(lbssd.len(), 3, "{csv}");
    assert!(lbssd[0].starts_with("lbssd,16,1,2,2,"));
    assert!(lbssd[1].starts_with("lbssd,16,2,2,2,"));
    assert!(lbssd[2].starts_with("lbssd,16,mean,2,2,"));
    let fig5_col = lines[0].split(',').position(|c| c == "fig5").unwrap();
    let fig5_mean: f64 = lbssd[2].split(',').nth(fig5_col).unwrap().parse().unwrap();
    assert!((fig5_mean - means[0].fig5).abs() < 1e-3);
    assert!(
        lines.iter().any(|l| l.starts_with("wks,0,,2,400,")),
        "{csv}"
    );
    let md = std::fs::read_to_string(dir.join("w.md")).unwrap();
    assert!(md.contains("### Over seeds 1, 2"), "{md}");
    assert!(md.contains("| lbssd-16 | 2 |"), "{md}");
    let pairs = std::fs::read_to_string(dir.join("w_pairs.csv")).unwrap();
    assert!(pairs.lines().next().unwrap().ends_with(",seed"));
    std::fs::remove_dir_all(&dir).ok();
    // A single-seed report has no seeds file.
    let dir1 = std::env::temp_dir().join(format!("lbssd-seeds1-{}", std::process::id()));
    assert_eq!(
        write_report(&dir1, "w", "W", "", &one).unwrap().paths.len(),
        5
    );
    assert!(!dir1.join("w_seeds.csv").exists());
    std::fs::remove_dir_all(&dir1).ok();

    // Zero seeds is a configuration error, not an empty report.
    match run(&shapes, 0) {
        Err(ExperimentError::Config(msg)) => assert!(msg.contains("at least 1"), "{msg}"),
        other => panic!("expected a Config error, got {other:?}"),
    }
}
