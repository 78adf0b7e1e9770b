//! Prints the result lines the firmware must print for its embedded test data, computed on the
//! host with `lbssd-core` (see `lbssd_firmware_sim::testdata`). `firmware-sim/run.sh` compares
//! them with the firmware's output under QEMU, line by line.
#![deny(missing_docs)]

use lbssd_firmware_sim::app::write_result_line;
use lbssd_firmware_sim::testdata::generate;

fn main() {
    let data = generate();
    let mut out = String::new();
    for q in 0..data.codes.len() {
        write_result_line(
            &mut out,
            q,
            data.targets[q],
            data.codes[q],
            data.int8_codes[q],
            data.top1[q],
            &data.topk[q],
        )
        .expect("writing to a String cannot fail");
    }
    print!("{out}");
}
