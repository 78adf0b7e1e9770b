//! Across crates: a model written with `lbssd-core` is read back by the `lbssd` binary, and a
//! corrupted copy makes the binary fail with a message that names the file and the problem.

use lbssd_core::{Activation, F32Le, Layer, Model, Normalization, SplineTable};
use std::path::PathBuf;
use std::process::Command;

/// The `lbssd` binary built by `cargo test --workspace` (it sits next to the `deps/` folder that
/// holds this test executable).
fn lbssd_binary() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target dir");
    let bin = dir.join(format!("lbssd{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} not built: run `cargo test --workspace` (or `cargo build -p lbssd-trainer`) first",
        bin.display()
    );
    bin
}

fn model_file() -> Vec<u8> {
    let w: Vec<u8> = (0..8 * 32)
        .flat_map(|k| ((k as f32 * 0.37).sin()).to_le_bytes())
        .collect();
    let b = vec![0u8; 32 * 4];
    let layer = Layer {
        inputs: 8,
        outputs: 32,
        activation: Activation::Tanh,
        weights: F32Le::new(&w).unwrap().into(),
        bias: F32Le::new(&b).unwrap(),
    };
    let spline = SplineTable {
        bases: 8,
        origin: -7.5,
        spacing: 2.5,
    };
    let model = Model::new(32, 20, spline, Normalization::None, &[layer]).unwrap();
    let mut out = vec![0u8; model.encoded_len()];
    model.write(&mut out).unwrap();
    out
}

#[test]
fn binary_inspects_a_core_written_model_and_rejects_a_corrupted_one() {
    let dir = std::env::temp_dir().join(format!("lbssd-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.lbssd");
    let bytes = model_file();
    std::fs::write(&good, &bytes).unwrap();

    let out = Command::new(lbssd_binary())
        .arg("inspect")
        .arg(&good)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("32 bits, 20 eigenpairs, 8 bases (origin -7.5, spacing 2.5), no normalisation, 8-32 tanh"),
        "{text}"
    );

    let bad = dir.join("bad.lbssd");
    let mut corrupted = bytes.clone();
    let last = corrupted.len() - 1;
    corrupted[last] ^= 0x40;
    std::fs::write(&bad, &corrupted).unwrap();
    let out = Command::new(lbssd_binary())
        .arg("inspect")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("bad.lbssd"), "{err}");
    assert!(err.contains("CRC-32"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
