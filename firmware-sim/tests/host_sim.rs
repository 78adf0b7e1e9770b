//! The host simulation: the firmware loop (`lbssd_firmware_sim::app::run`) on the firmware's test
//! data, under the firmware's limits — every heap allocation fails while the loop runs (a global
//! allocator that refuses them), the working memory is the firmware's fixed-size `Workspace`,
//! and the loop runs on a thread whose stack is the firmware's stack budget (`MIN_STACK_BYTES`).
//!
//! It checks that every descriptor and match, of the `f32` model and of its int8 twin, equals the
//! host core's expected results and that the report's result lines are exactly the ones
//! `fw-expect` prints (the lines `run.sh` compares with the firmware's output under QEMU). It runs
//! twice: on the default test model, and on the random model with a 100-energy WKS block (which
//! the loop streams: `Model::shape_basis_streamed`, against the host's `E × s` table).
//!
//! `harness = false`: the test owns `main`, so no test-harness thread allocates while the
//! allocator is armed.

use std::alloc::{GlobalAlloc, Layout, System};
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use lbssd_firmware_sim::app::{run, NoClock, Workspace};
use lbssd_firmware_sim::limits::MIN_STACK_BYTES;
use lbssd_firmware_sim::testdata::{generate_for, ModelChoice, TestData};

/// Refuses every allocation while [`ARMED`] is set (and counts the attempts); otherwise defers to
/// the system allocator, so the test can set up before and report after.
struct FirmwareAllocator;

static ARMED: AtomicBool = AtomicBool::new(false);
static REFUSED: AtomicUsize = AtomicUsize::new(0);

// SAFETY: defers to `System` for every allocation it does not refuse; a refusal returns null,
// which is the documented way to report failure.
unsafe impl GlobalAlloc for FirmwareAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.load(Ordering::SeqCst) {
            REFUSED.fetch_add(1, Ordering::SeqCst);
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: every non-null pointer we handed out came from `System`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: FirmwareAllocator = FirmwareAllocator;

/// A `fmt::Write` into a buffer allocated up front; writing past its capacity is an error, never
/// a reallocation.
struct FixedText(Vec<u8>);

impl fmt::Write for FixedText {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if self.0.len() + s.len() > self.0.capacity() {
            return Err(fmt::Error);
        }
        self.0.extend_from_slice(s.as_bytes());
        Ok(())
    }
}

/// Runs the loop on `data` under the firmware's limits; returns the failures found.
fn simulate(name: &str, data: TestData) -> Vec<String> {
    let expected_lines = data.expected_lines();
    // Made here, not on the firmware thread: an unoptimised `Box::new` builds the 14 KiB value
    // on the stack first, which the device never does (its workspace is a `static`).
    let mut ws = Box::new(Workspace::new());
    let firmware = std::thread::Builder::new()
        .name("firmware".into())
        .stack_size(MIN_STACK_BYTES)
        .spawn(move || {
            let inputs = data.inputs();
            let mut out = FixedText(Vec::with_capacity(16 * 1024));
            REFUSED.store(0, Ordering::SeqCst);
            ARMED.store(true, Ordering::SeqCst);
            let result = run(&inputs, &mut ws, &mut out, &mut NoClock);
            ARMED.store(false, Ordering::SeqCst);
            (result, out.0)
        })
        .expect("spawn the firmware thread");
    let (result, text) = firmware.join().expect("the firmware loop panicked");
    let text = String::from_utf8(text).expect("UTF-8 report");

    let mut failures = Vec::new();
    let refused = REFUSED.load(Ordering::SeqCst);
    if refused != 0 {
        failures.push(format!(
            "{name}: the loop tried to allocate {refused} times"
        ));
    }
    match result {
        Err(e) => failures.push(format!("{name}: the loop failed: {e}")),
        Ok(outcome) if !outcome.passed() => {
            failures.push(format!("{name}: mismatches: {outcome:?}"))
        }
        Ok(outcome) => {
            if outcome.costs != Default::default() {
                failures.push(format!("{name}: costs reported without a clock"));
            }
            if outcome.model_bytes.int8 * 3 > outcome.model_bytes.f32 {
                failures.push(format!(
                    "{name}: int8 model not much smaller: {:?}",
                    outcome.model_bytes
                ));
            }
            println!(
                "host simulation, {name}: {} queries bit-identical to the host core (f32 and \
                 int8), true top-1 {}/{} (int8 {}/{}), {} bits differ",
                outcome.queries,
                outcome.true_hits,
                outcome.queries,
                outcome.int8_true_hits,
                outcome.queries,
                outcome.int8_bits_changed
            );
        }
    }
    let got: String = text
        .lines()
        .filter(|l| l.starts_with("q "))
        .flat_map(|l| [l, "\n"])
        .collect();
    if got != expected_lines {
        failures.push(format!(
            "{name}: result lines differ from fw-expect's:\n{got}\nexpected:\n{expected_lines}"
        ));
    }
    if !text.contains("PASS") || text.contains("MISMATCH") {
        failures.push(format!("{name}: report does not say PASS:\n{text}"));
    }
    failures
}

fn main() {
    let mut failures = Vec::new();
    let cases = [("default model", 0u16), ("model with a WKS block", 100)];
    for (name, wks_energies) in cases {
        let data = generate_for(&ModelChoice::Random { wks_energies }).expect("test data");
        failures.extend(simulate(name, data));
    }
    if failures.is_empty() {
        println!("host_sim: {} passed, 0 failed", cases.len());
    } else {
        for f in &failures {
            eprintln!("host_sim failure: {f}");
        }
        println!("host_sim: 0 passed, {} failed", cases.len());
        std::process::exit(1);
    }
}
