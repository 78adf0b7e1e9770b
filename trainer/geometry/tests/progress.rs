//! The eigensolver's progress reports (`lbssd_geometry::progress`): a reporter sees the factor
//! stage, Lanczos reports with growing bases and the refinement, and installing one changes no
//! bit of the result; ZoomOut reports each of its steps. Its own test binary, one test: the
//! reporter is process-wide.

use lbssd_geometry::eigen::{solve, EigenParams};
use lbssd_geometry::operators::build;
use lbssd_geometry::progress::{set_reporter, Progress, Stage};
use lbssd_geometry::refine::{zoomout, SpectralShape, ZoomOutParams};
use lbssd_geometry::shapes::worm::{worm, WormParams};
use std::sync::Mutex;

static SEEN: Mutex<Vec<Progress>> = Mutex::new(Vec::new());

fn record(p: &Progress) {
    SEEN.lock().unwrap().push(*p);
}

#[test]
fn reports_follow_the_solve_and_change_nothing() {
    let mesh = worm(&WormParams::default(), 2, 11);
    let ops = build(&mesh).unwrap();
    let params = EigenParams {
        k: 60,
        ..EigenParams::default()
    };
    let plain = solve(&ops.stiffness, &ops.mass, &params).unwrap();
    assert!(!plain.stats.dense, "the test needs the Lanczos path");
    set_reporter(Some(record));
    let watched = solve(&ops.stiffness, &ops.mass, &params).unwrap();
    set_reporter(None);
    // Bit-identical results with a reporter installed.
    assert_eq!(plain.values, watched.values);
    assert_eq!(plain.residuals, watched.residuals);
    let (n, k) = (plain.n(), plain.k());
    for j in 0..k {
        for i in 0..n {
            assert_eq!(
                plain.vectors[(i, j)].to_bits(),
                watched.vectors[(i, j)].to_bits()
            );
        }
    }
    let seen = SEEN.lock().unwrap().clone();
    assert_eq!(seen.first().map(|p| p.stage), Some(Stage::Factor));
    assert_eq!(seen.last().map(|p| p.stage), Some(Stage::Refine));
    assert_eq!(seen.last().map(|p| p.converged), Some(60));
    let lanczos: Vec<&Progress> = seen.iter().filter(|p| p.stage == Stage::Lanczos).collect();
    assert!(lanczos.len() >= 4, "{} Lanczos reports", lanczos.len());
    for p in &lanczos {
        assert!(
            p.done < p.total && p.wanted == 60 && p.converged <= 60,
            "{p:?}"
        );
    }
    // Within one run (no restart between them) the basis grows one block at a time.
    for w in lanczos.windows(2) {
        if w[0].restarts == w[1].restarts && w[1].done > w[0].done {
            assert_eq!(w[1].done - w[0].done, params.block_size);
        }
    }
    // Removing the reporter stops the reports.
    let before = SEEN.lock().unwrap().len();
    solve(&ops.stiffness, &ops.mass, &params).unwrap();
    assert_eq!(SEEN.lock().unwrap().len(), before);

    // ZoomOut: one report before the first step, one after each step of the schedule and one
    // after the final map of every vertex (the iterations run on a sample here).
    let shape = SpectralShape {
        vectors: plain.vectors.as_ref(),
        mass: &ops.mass,
    };
    let zo = ZoomOutParams {
        k_start: 10,
        k_end: 40,
        step: 10,
        samples: 300,
        ..Default::default()
    };
    let init: Vec<u32> = (0..n as u32).collect();
    let quiet = zoomout(shape, shape, &init, &zo, None).unwrap();
    SEEN.lock().unwrap().clear();
    set_reporter(Some(record));
    let loud = zoomout(shape, shape, &init, &zo, None).unwrap();
    set_reporter(None);
    assert_eq!(quiet.map, loud.map);
    let seen = SEEN.lock().unwrap().clone();
    let steps: Vec<(usize, usize, usize)> = seen
        .iter()
        .map(|p| (p.done, p.total, p.converged))
        .collect();
    assert!(seen
        .iter()
        .all(|p| p.stage == Stage::ZoomOut && p.wanted == 40));
    assert_eq!(
        steps,
        vec![
            (0, 5, 0),
            (1, 5, 10),
            (2, 5, 20),
            (3, 5, 30),
            (4, 5, 40),
            (5, 5, 40)
        ]
    );
}
