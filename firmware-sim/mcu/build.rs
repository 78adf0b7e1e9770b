//! Puts `memory.x` on the linker's search path, links with cortex-m-rt's `link.x`, and generates
//! the firmware's test data and expected results (`$OUT_DIR/data.rs`, `$OUT_DIR/model.lbssd`)
//! with `lbssd_firmware_sim::testdata` on the host.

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

    let data = lbssd_firmware_sim::testdata::generate();
    let model_path = out.join("model.lbssd");
    fs::write(&model_path, &data.model).expect("write model.lbssd");
    let source = data.to_rust_source(model_path.to_str().expect("UTF-8 OUT_DIR"));
    fs::write(out.join("data.rs"), source).expect("write data.rs");
}
