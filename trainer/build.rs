//! Build script: records the git commit the binary is built from (`LBSSD_GIT_COMMIT`, read by
//! `lbssd_trainer::evaluation::report::provenance`), so every results table can name it.
//! `<12 hex digits>`, with `+dirty` when tracked files differ from that commit, or `unknown`
//! outside a git checkout (a crates.io build, a tarball) or without `git`.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    // Re-run on a new commit or checkout (the worktree's HEAD log) and on any source edit (the
    // dirty flag).
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/logs/HEAD");
    }
    for src in ["src", "geometry/src", "../core/src", "../Cargo.lock"] {
        println!("cargo:rerun-if-changed={src}");
    }
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{c}+dirty")
            } else {
                c
            }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=LBSSD_GIT_COMMIT={commit}");
}
