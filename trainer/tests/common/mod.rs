//! Helpers shared by the trainer's integration tests: running the real `lbssd` binary and one
//! scratch-folder convention. Each test file includes this module (`mod common;`) and uses what
//! it needs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `lbssd` binary of this build with `args` and waits for it.
pub fn lbssd(args: &[&str]) -> Output {
    lbssd_env(&[], args)
}

/// [`lbssd`] with extra environment variables.
pub fn lbssd_env(env: &[(&str, &str)], args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .envs(env.iter().copied())
        .args(args)
        .output()
        .expect("run lbssd")
}

/// Runs `lbssd` with `args` split at white space, `{d}` replaced by `d`: its exit code and
/// stderr.
pub fn lbssd_in(d: &Path, args: &str) -> (Option<i32>, String) {
    let ds = d.to_str().unwrap();
    let args: Vec<String> = args
        .split_whitespace()
        .map(|a| a.replace("{d}", ds))
        .collect();
    let out = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .args(&args)
        .output()
        .expect("run lbssd");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// An empty folder `name` under Cargo's per-target scratch directory (`CARGO_TARGET_TMPDIR`),
/// emptied if an earlier run left it; each test passes its own `name`.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `p` as `&str` (test paths are UTF-8).
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
