//! `lbssd bench` runs end to end at tiny sizes and prints its tables (figures are not checked:
//! speed goals live in the benchmark output, not in tests).

mod common;

use common::{lbssd, lbssd_env, scratch};

#[test]
fn bench_match_prints_its_table_checks_the_core_and_writes_csv() {
    let d = scratch("bench-match");
    let csv = d.join("m.csv");
    let out = lbssd(&[
        "bench",
        "match",
        "--sizes",
        "700",
        "--bits",
        "16,32,64",
        "--k",
        "1,10",
        "--threads",
        "1,2",
        "--repeat",
        "1",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 3 widths x 2 k x 2 thread counts.
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.starts_with("| 700 × 700"))
            .count(),
        12,
        "{stdout}"
    );
    // The fast matcher equals the core at every width, top-1 and top-10.
    assert_eq!(
        stdout.matches("identical results: yes").count(),
        6,
        "{stdout}"
    );
    assert!(stdout.contains("FAISS not run"));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(lbssd_trainer::cli::bench::CSV_HEADER));
    assert_eq!(text.lines().count(), 1 + 12 + 6);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bench_match_rejects_unsupported_widths() {
    let out = lbssd(&["bench", "match", "--sizes", "10", "--bits", "128"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bits 128"));
}

#[test]
fn bench_encode_prints_throughput_and_agreement() {
    let out = lbssd(&[
        "bench",
        "encode",
        "--vertices",
        "600",
        "--threads",
        "1",
        "--repeat",
        "1",
        "--no-shapes",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("| lbssd batched (f32 GEMM) | 1 | 600 |"),
        "{stdout}"
    );
    assert!(
        stdout.contains("| lbssd_core per vertex | 1 | 60 |"),
        "{stdout}"
    );
    assert!(stdout.contains("% agree"), "{stdout}");
}

#[test]
fn bench_train_times_both_recipes_on_the_demo() {
    let out = lbssd(&[
        "bench", "train", "--demo", "--pairs", "1000", "--epochs", "1", "--bits", "16",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("| default | 16 | 1000 | 1 |"), "{stdout}");
    assert!(stdout.contains("| paper | 16 | 1000 | 1 |"), "{stdout}");
}

#[test]
fn bench_memory_reports_every_stage_of_a_small_mesh() {
    let d = scratch("bench-memory");
    let mesh = d.join("sphere.off");
    lbssd_trainer::formats::mesh::write_off(
        &mesh,
        &lbssd_trainer::geometry::shapes::icosphere(3, 1.0),
    )
    .unwrap();
    let out = lbssd(&[
        "bench",
        "memory",
        "--mesh",
        mesh.to_str().unwrap(),
        "-k",
        "300",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stage in lbssd_trainer::cli::bench::memory::STAGES {
        assert!(
            stdout.contains(&format!("| {stage} |")),
            "{stage}: {stdout}"
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bench_match_gives_each_backend_its_own_rows_and_names_the_cpu() {
    use lbssd_trainer::encoding::fastmatch::Backend;
    let names: Vec<&str> = Backend::available().iter().map(|b| b.name()).collect();
    let list = names.join(",");
    let out = lbssd(&[
        "bench",
        "match",
        "--sizes",
        "300",
        "--bits",
        "16,64",
        "--k",
        "1,10",
        "--threads",
        "1",
        "--repeat",
        "1",
        "--backend",
        &list,
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in &names {
        let rows = stdout
            .lines()
            .filter(|l| l.starts_with("| 300 × 300") && l.contains(&format!("| {name} |")))
            .count();
        assert_eq!(rows, 4, "{name}: {stdout}");
    }
    // Every backend is checked against lbssd_core in every case (2 widths x 2 k).
    assert_eq!(
        stdout.matches("identical results: yes").count(),
        4 * names.len(),
        "{stdout}"
    );
    assert!(stdout.contains("\nCPU: "), "{stdout}");
}

#[test]
fn an_unknown_backend_or_isa_is_refused_with_the_valid_names() {
    let out = lbssd(&["bench", "match", "--sizes", "10", "--backend", "sse9"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("sse9") && err.contains("portable, avx2"),
        "{err}"
    );
    let out = lbssd_env(
        &[("LBSSD_ISA", "avx9")],
        &["bench", "match", "--sizes", "10"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("LBSSD_ISA=avx9"));
}

/// `LBSSD_ISA=avx2` on an AVX-512 CPU with CPUID faulting: AVX-512 is gone for the process (its
/// backend refused, `auto` runs AVX2, the report says so). Skipped on other CPUs.
#[test]
fn lbssd_isa_avx2_hides_avx512_from_the_process() {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let flags = cpuinfo
        .lines()
        .find(|l| l.starts_with("flags"))
        .unwrap_or_default();
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    if !(has("avx512f") && has("avx2") && has("cpuid_fault")) {
        eprintln!("skipped: this CPU has no AVX-512 or no CPUID faulting");
        return;
    }
    let env = [("LBSSD_ISA", "avx2")];
    let args = [
        "bench",
        "match",
        "--sizes",
        "64",
        "--bits",
        "64",
        "--k",
        "1",
        "--threads",
        "1",
    ];
    let out = lbssd_env(&env, &[&args[..], &["--backend", "avx512"]].concat());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot run it"), "{err}");
    let out = lbssd_env(&env, &[&args[..], &["--repeat", "1"]].concat());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("| avx2 |"), "{stdout}");
    assert!(
        stdout.contains("AVX-512 hidden by LBSSD_ISA=avx2"),
        "{stdout}"
    );
}
