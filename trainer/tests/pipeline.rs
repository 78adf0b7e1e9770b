//! The whole learning pipeline on small procedural shapes: spectra, geodesic balls, training,
//! baselines and evaluation. Deterministic (fixed seeds); asserts that learning helps.

use lbssd_trainer::evaluation::demo::{run, DemoConfig};
use lbssd_trainer::evaluation::methods::MethodKind;
use lbssd_trainer::evaluation::report::summarise;
use lbssd_trainer::geometry::shapes::worm::WormParams;
use lbssd_trainer::learning::recipe::TrainConfig;

#[test]
fn lbssd_beats_its_binary_baselines_on_held_out_worm_poses() {
    let eigenpairs = 50;
    let cfg = DemoConfig {
        worm: WormParams {
            rings: 36,
            around: 16,
            cap_rings: 3,
            ..WormParams::default()
        },
        train: 5,
        test: 3,
        eigenpairs,
        bits: vec![32],
        methods: vec![
            MethodKind::Lbssd,
            MethodKind::WksLsh,
            MethodKind::HksLsh,
            MethodKind::Wks,
        ],
        train_config: TrainConfig {
            eigenpairs,
            bases: 30,
            references: 120,
            pairs: 60_000,
            epochs: 3,
            batch: 1024,
            ..TrainConfig::default_recipe(32)
        },
        samples: 100,
        seed: 7,
    };
    let mut lines = Vec::new();
    let results = run(&cfg, &mut |s| lines.push(s.to_string())).unwrap().pairs;
    for l in &lines {
        println!("{l}");
    }
    let s = summarise(&results);
    assert_eq!(results.len(), 4 * 6, "4 methods x 6 ordered test pairs");
    let get = |m: MethodKind| s.iter().find(|x| x.method == m).unwrap();
    let (lb, wl, hl) = (
        get(MethodKind::Lbssd),
        get(MethodKind::WksLsh),
        get(MethodKind::HksLsh),
    );
    for base in [wl, hl] {
        assert!(
            lb.cmc[3] > base.cmc[3],
            "hit@5%: lbssd {} vs {:?} {}",
            lb.cmc[3],
            base.method,
            base.cmc[3]
        );
        assert!(
            lb.fig5 > base.fig5,
            "fig5: lbssd {} vs {:?} {}",
            lb.fig5,
            base.method,
            base.fig5
        );
    }
    // Far better than chance (5% of candidates gives a 5% hit rate at random).
    assert!(lb.cmc[3] > 0.4, "lbssd hit@5% = {}", lb.cmc[3]);
    // Deterministic: the same configuration gives the same numbers.
    let again = run(&cfg, &mut |_| {}).unwrap();
    assert_eq!(summarise(&again.pairs)[0].cmc, lb.cmc);
}
