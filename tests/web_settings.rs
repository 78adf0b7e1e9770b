//! The web test's reference map (`web/run-tests.sh`) is `lbssd correspond` at the page's
//! refinement sample: the script writes the number out, so this checks it against
//! `refine::zoomout::BROWSER_SAMPLES`, the constant the page (`trainer/geometry/wasm`) runs with.

use lbssd_trainer::geometry::refine::zoomout::BROWSER_SAMPLES;
use std::path::Path;

#[test]
fn the_web_tests_reference_map_uses_the_pages_sample() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/run-tests.sh");
    let text =
        std::fs::read_to_string(&script).unwrap_or_else(|e| panic!("{}: {e}", script.display()));
    // The one `lbssd correspond` line that writes the reference map.
    let line = text
        .lines()
        .find(|l| l.contains(" correspond ") && l.contains("-o map.txt"))
        .expect("web/run-tests.sh: no `lbssd correspond … -o map.txt` line");
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words
        .iter()
        .position(|&w| w == "--samples")
        .expect("the reference map names its --samples");
    let samples: usize = words[at + 1].parse().expect("--samples is a number");
    assert_eq!(
        samples, BROWSER_SAMPLES,
        "web/run-tests.sh compares the page with --samples {samples}, the page runs {BROWSER_SAMPLES}"
    );
}
