//! Puts `memory.x` on the linker's search path, links with cortex-m-rt's `link.x`, and generates
//! the firmware's test data and expected results (`$OUT_DIR/data.rs`, `$OUT_DIR/model.lbssd`,
//! `$OUT_DIR/model-int8.lbssd`) with `lbssd_firmware_sim::testdata` on the host. The model is
//! chosen by `LBSSD_FW_MODEL` (unset: the random test model; `random-wks`: the random model with
//! a WKS block; else the path of a model file).

use std::env;
use std::fs;
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");

    println!(
        "cargo:rerun-if-env-changed={}",
        lbssd_firmware_sim::testdata::MODEL_ENV
    );
    let choice = match lbssd_firmware_sim::testdata::ModelChoice::from_env() {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    if let Ok(path) = env::var(lbssd_firmware_sim::testdata::MODEL_ENV) {
        if std::path::Path::new(&path).is_file() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    let data = match lbssd_firmware_sim::testdata::generate_for(&choice) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    let model_path = out.join("model.lbssd");
    let int8_path = out.join("model-int8.lbssd");
    fs::write(&model_path, &data.model).expect("write model.lbssd");
    fs::write(&int8_path, &data.model_int8).expect("write model-int8.lbssd");
    let source = data.to_rust_source(
        model_path.to_str().expect("UTF-8 OUT_DIR"),
        int8_path.to_str().expect("UTF-8 OUT_DIR"),
    );
    fs::write(out.join("data.rs"), source).expect("write data.rs");
}
