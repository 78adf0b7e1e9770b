//! Writes the browser demo's pack and what the native core computes on it:
//!
//! ```text
//! cargo run -p lbssd-trainer --example web_demo_pack -- OUT_DIR
//! ```
//!
//! `OUT_DIR/demo.lbssdweb` is the pack (`lbssd_trainer::formats::web_pack`, procedural pair, untrained
//! model); `OUT_DIR/expected.json` holds the native match counts and hashes that the browser test
//! compares with the page. `web/build.sh` runs this with `OUT_DIR = web/demo`.

use lbssd_trainer::evaluation::web_demo::{demo, DemoParams};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: web_demo_pack OUT_DIR")?
        .into();
    std::fs::create_dir_all(&dir)?;
    let t = std::time::Instant::now();
    let d = demo(&DemoParams::default())?;
    let bytes = d.pack.to_bytes()?;
    std::fs::write(dir.join("demo.lbssdweb"), &bytes)?;
    std::fs::write(dir.join("expected.json"), d.expected_json())?;
    println!(
        "{}: {} bytes, {} + {} vertices, {} of {} top-1 matches correct, {} mutual ({:.1} s)",
        dir.join("demo.lbssdweb").display(),
        bytes.len(),
        d.codes_a.len(),
        d.codes_b.len(),
        d.correct,
        d.codes_a.len(),
        d.mutual,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
