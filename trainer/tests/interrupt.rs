//! SIGINT through the real `lbssd` binary: the job stops, exits with 130, and leaves no output
//! file and no temporary file.

mod common;

use common::scratch;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Writes a mesh fixture while holding [`IN_PROCESS`], so the in-process test that calls
/// `atomic::remove_pending` cannot remove its temporary file mid-write.
fn write_fixture(path: &Path, mesh: &lbssd_trainer::geometry::mesh::Mesh) {
    let _flag = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    lbssd_trainer::formats::mesh::write_off(path, mesh).unwrap();
}

fn sigint(child: &Child) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: `kill` only sends a signal to our own child process; no memory is involved.
    let rc = unsafe { libc::kill(pid, libc::SIGINT) };
    assert_eq!(rc, 0, "kill failed");
}

/// Waits for the child to exit, at most `limit`; its exit code.
fn wait(child: &mut Child, limit: Duration) -> Option<i32> {
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("lbssd did not stop within {limit:?} of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every file under `d` (recursively), as paths relative to it.
fn files(d: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap().filter_map(|e| e.ok()) {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p.strip_prefix(d).unwrap_or(&p).display().to_string());
        }
    }
    out
}

#[test]
fn sigint_stops_a_spectrum_run_without_output() {
    let d = scratch("interrupt_spectrum");
    let input = d.join("input");
    std::fs::create_dir_all(&input).unwrap();
    // 40,962 vertices, 300 eigenpairs: many seconds of Lanczos iterations.
    let mesh = input.join("sphere.off");
    write_fixture(&mesh, &lbssd_trainer::geometry::shapes::icosphere(6, 1.0));
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .arg("spectrum")
        .arg(&mesh)
        .args(["-k", "300", "-o"])
        .arg(out.join("sphere.spec"))
        .arg("--npz")
        .arg(out.join("sphere.npz"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The mesh line is printed once the mesh is read, right before the eigensolve.
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert!(line.starts_with("mesh:"), "{line}");
    std::thread::sleep(Duration::from_millis(300));
    sigint(&child);
    let code = wait(&mut child, Duration::from_secs(60));
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert_eq!(code, Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted (SIGINT); no output was written"),
        "{stderr}"
    );
    assert_eq!(files(&out), Vec::<String>::new());
}

#[test]
fn sigint_stops_the_demo_without_output() {
    let d = scratch("interrupt_demo");
    let out = d.join("demo");
    let log = d.join("train.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lbssd"))
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .arg("--log")
        .arg(&log)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The demo first logs what it generates, then computes spectra and trains for a minute.
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("generating"), "{line}");
    std::thread::sleep(Duration::from_millis(1500));
    sigint(&child);
    let code = wait(&mut child, Duration::from_secs(60));
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    assert_eq!(code, Some(130), "{rest}");
    assert!(rest.contains("no output was written"), "{rest}");
    // The output folder may exist (it is created first) but holds nothing; no log either.
    let left: Vec<String> = if out.exists() {
        files(&out)
    } else {
        Vec::new()
    };
    assert_eq!(left, Vec::<String>::new());
    assert_eq!(files(&d), Vec::<String>::new());
}

#[test]
fn sigint_stops_a_many_source_geodesics_solve_without_output() {
    let d = scratch("interrupt_geodesics");
    let input = d.join("input");
    std::fs::create_dir_all(&input).unwrap();
    // 40,962 vertices and 256 sources: 8 batches of heat and Poisson solves, several seconds.
    let mesh = input.join("sphere.off");
    write_fixture(&mesh, &lbssd_trainer::geometry::shapes::icosphere(6, 1.0));
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lbssd"));
    cmd.arg("geodesics").arg(&mesh);
    for s in (0..256).map(|i| i * 160) {
        cmd.arg("-s").arg(s.to_string());
    }
    let mut child = cmd
        .arg("-o")
        .arg(out.join("d.npy"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The mesh line is printed once the mesh is read, before the factorisations and the solve.
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert!(line.starts_with("mesh:"), "{line}");
    std::thread::sleep(Duration::from_millis(800));
    sigint(&child);
    let code = wait(&mut child, Duration::from_secs(60));
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("no output was written"), "{stderr}");
    // The solve stopped part-way: it never reported finishing all 256 sources.
    assert!(
        !rest.contains("256 sources"),
        "the solve ran to the end: {rest}"
    );
    assert_eq!(files(&out), Vec::<String>::new());
}

/// Serialises the tests that raise the process-wide interrupt flag or clear the registry of
/// temporary files in this process, and the fixture writes they could disturb.
static IN_PROCESS: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// In-process: the many-source solve polls the flag between batches (the callback raises it
/// after the first batch; the second never runs), and building a solver polls it too. This test
/// binary's other tests run `lbssd` as child processes, so the flag does not disturb them.
#[test]
fn heat_geodesics_poll_the_interrupt_flag_between_batches() {
    let _flag = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    use lbssd_trainer::geometry::geodesic::{GeodesicError, HeatGeodesics, BATCH};
    use lbssd_trainer::geometry::interrupt;
    let sphere = lbssd_trainer::geometry::shapes::icosphere(2, 1.0);
    let solver = HeatGeodesics::new(&sphere).unwrap();
    let sources: Vec<usize> = (0..3 * BATCH).map(|i| i % sphere.vertices.len()).collect();
    let mut calls = Vec::new();
    let r = solver.distances_with_progress(&sources, &mut |done, total| {
        calls.push((done, total));
        interrupt::request();
    });
    let building = HeatGeodesics::new(&sphere).map(|_| ());
    interrupt::reset();
    assert!(matches!(r, Err(GeodesicError::Interrupted(_))), "{r:?}");
    assert_eq!(calls, vec![(BATCH, 3 * BATCH)]);
    assert!(matches!(building, Err(GeodesicError::Interrupted(_))));
    // Without the flag the same query runs to the end.
    let mut calls = 0;
    let d = solver
        .distances_with_progress(&sources, &mut |_, _| calls += 1)
        .unwrap();
    assert_eq!((d.ncols(), calls), (3 * BATCH, 3));
}

/// In-process: a transaction never commits once SIGINT's flag is up (its staged files are
/// removed when it is dropped), and the immediate-exit cleanup of a second Ctrl-C
/// (`atomic::remove_pending`) removes staged files too.
#[test]
fn staged_outputs_are_not_committed_after_an_interrupt() {
    use lbssd_trainer::formats::atomic::{remove_pending, CommitError, Transaction};
    let _flag = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    let d = scratch("interrupt_transaction");
    std::fs::write(d.join("a.txt"), b"old").unwrap();
    let mut tx = Transaction::new();
    tx.write_bytes(&d.join("a.txt"), b"new").unwrap();
    tx.write_bytes(&d.join("b.txt"), b"new").unwrap();
    assert_eq!(files(&d).len(), 3, "two staged temporaries and a.txt");
    lbssd_trainer::geometry::interrupt::request();
    let r = tx.commit();
    lbssd_trainer::geometry::interrupt::reset();
    assert!(matches!(r, Err(CommitError::Interrupted)), "{r:?}");
    assert_eq!(files(&d), vec!["a.txt".to_string()]);
    assert_eq!(std::fs::read(d.join("a.txt")).unwrap(), b"old");
    let mut tx = Transaction::new();
    tx.create_dir_all(&d.join("sub")).unwrap();
    tx.write_bytes(&d.join("sub/c.txt"), b"c").unwrap();
    remove_pending();
    assert_eq!(files(&d), vec!["a.txt".to_string()]);
    drop(tx);
    assert!(!d.join("sub").exists());
}
