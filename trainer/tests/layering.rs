//! The trainer's folders import only from the folders below them:
//! geometry (its own crate, `lbssd-geometry`) < encoding < learning < formats < evaluation < cli.
//! Every source file of `trainer/src` except `lib.rs` and `main.rs` sits in one of those
//! folders, and no code line (unit tests included) names a folder above its own.

use std::path::{Path, PathBuf};

/// The folders in import order: each may use the ones before it.
const LAYERS: [&str; 5] = ["encoding", "learning", "formats", "evaluation", "cli"];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of `text` without comments (line comments, doc comments) and string literals, so
/// that a path named in prose or in a message is not taken for an import.
fn code_only(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut kept = String::new();
        for (i, c) in line.char_indices() {
            if !in_str && c == '/' && line[i..].starts_with("//") {
                break;
            }
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                kept.push(c);
            }
            prev = c;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// The folders of this crate that `code` refers to through `crate::` paths.
fn crate_refs(code: &str) -> Vec<String> {
    code.match_indices("crate::")
        .filter(|(i, _)| {
            // `crate::` itself, not `lbssd_crate::` or `$crate::`.
            !code[..*i]
                .chars()
                .last()
                .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$')
        })
        .map(|(i, _)| {
            code[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        })
        .collect()
}

#[test]
fn no_folder_imports_from_a_folder_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let mut checked = 0;
    let mut violations = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        if rel.components().count() == 1 {
            assert!(
                top == "lib.rs" || top == "main.rs",
                "{} is not in a folder that names its concern",
                rel.display()
            );
            continue;
        }
        let rank = LAYERS
            .iter()
            .position(|l| *l == top)
            .unwrap_or_else(|| panic!("{}: folder {top} is not a known layer", rel.display()));
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        assert!(
            !code.contains("super::super"),
            "{}: reaches outside its folder with super::super",
            rel.display()
        );
        for r in crate_refs(&code) {
            if r == "geometry" {
                continue;
            }
            match LAYERS.iter().position(|l| *l == r) {
                Some(other) if other > rank => violations.push(format!(
                    "{} ({top}) imports crate::{r}, a folder above it",
                    rel.display()
                )),
                Some(_) => {}
                None => violations.push(format!(
                    "{}: crate::{r} is not a folder of the crate",
                    rel.display()
                )),
            }
        }
        checked += 1;
    }
    assert!(checked > 40, "only {checked} files checked");
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn the_check_sees_an_upward_import() {
    // The check itself: an upward path in code is found, one in a comment or a string is not.
    let code =
        code_only("use crate::cli::args::Ui; // crate::formats\nlet s = \"crate::evaluation\";\n");
    assert_eq!(crate_refs(&code), vec!["cli".to_string()]);
    assert_eq!(
        crate_refs("$crate::x; lbssd_crate::y"),
        Vec::<String>::new()
    );
}

#[test]
fn the_geometry_crate_depends_on_nothing_of_the_trainer() {
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("geometry/Cargo.toml"))
            .unwrap();
    for forbidden in ["lbssd-trainer", "clap", "indicatif", "plotters", "ctrlc"] {
        assert!(
            !manifest.contains(forbidden),
            "lbssd-geometry must not depend on {forbidden}"
        );
    }
    // rayon only behind the `parallel` feature.
    assert!(manifest.contains("rayon = { version = \"1.12\", optional = true }"));
}
