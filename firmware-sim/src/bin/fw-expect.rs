//! Prints the result lines the firmware must print for its embedded test data, computed on the
//! host with `lbssd-core` (see `lbssd_firmware_sim::testdata`; the model is chosen by
//! `LBSSD_FW_MODEL`, as in the firmware's build script). `firmware-sim/run.sh` compares them with
//! the firmware's output under QEMU, line by line.
#![deny(missing_docs)]

use lbssd_firmware_sim::testdata::{generate_for, ModelChoice};
use std::process::ExitCode;

fn main() -> ExitCode {
    match ModelChoice::from_env().and_then(|c| generate_for(&c)) {
        Ok(data) => {
            print!("{}", data.expected_lines());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fw-expect: {e}");
            ExitCode::FAILURE
        }
    }
}
