//! The test data and the budget: the limits match `mcu/memory.x`, the data is deterministic and
//! fits the device, and the expected results agree with a brute-force search.

use lbssd_core::Match;
use lbssd_firmware_sim::limits::*;
use lbssd_firmware_sim::testdata::generate;

/// The value of `NAME = <n>K;` in memory.x, in bytes.
fn memory_x_kib(text: &str, name: &str) -> usize {
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{name} ")))
        .unwrap_or_else(|| panic!("{name} not in memory.x"));
    let value = line.split('=').nth(1).unwrap().trim().trim_end_matches(';');
    value.trim_end_matches('K').parse::<usize>().unwrap() * 1024
}

#[test]
fn limits_match_the_linker_script() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mcu/memory.x");
    let text = std::fs::read_to_string(path).unwrap();
    assert_eq!(memory_x_kib(&text, "FLASH_SIZE"), FLASH_BYTES);
    assert_eq!(memory_x_kib(&text, "RAM_SIZE"), RAM_BYTES);
    assert_eq!(memory_x_kib(&text, "MIN_STACK"), MIN_STACK_BYTES);
    assert_eq!(FLASH_BYTES, 512 * 1024);
    assert_eq!(RAM_BYTES, 64 * 1024);
}

#[test]
fn data_is_deterministic_and_fits_the_device() {
    let a = generate();
    assert_eq!(a, generate());
    assert_eq!(a.model.len(), 114_720);
    let flash_data = a.model.len()
        + 4 * (a.eigenvalues.len() + a.rows.len() + a.targets.len())
        + 8 * (a.db.len() + a.codes.len())
        + 8 * (a.top1.len() + TOP_K * a.topk.len());
    assert!(flash_data < FLASH_BYTES / 2, "{flash_data} B of data");
    assert_eq!(a.db.len(), DB_LEN);
    assert_eq!(a.rows.len(), QUERIES * EIGENPAIRS);
    // The database must not be degenerate: many distinct codes.
    let mut distinct = a.db.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(
        distinct.len() > DB_LEN * 9 / 10,
        "{} distinct",
        distinct.len()
    );
}

#[test]
fn expected_results_agree_with_brute_force() {
    let d = generate();
    for (q, code) in d.codes.iter().enumerate() {
        let mut all: Vec<Match> =
            d.db.iter()
                .enumerate()
                .map(|(i, c)| Match {
                    distance: (code ^ c).count_ones(),
                    index: i as u32,
                })
                .collect();
        all.sort();
        assert_eq!(d.top1[q], all[0], "query {q}");
        assert_eq!(d.topk[q][..], all[..TOP_K], "query {q}");
    }
}

#[test]
fn the_generated_source_holds_every_value() {
    let d = generate();
    let src = d.to_rust_source("/nowhere/model.lbssd");
    assert!(
        src.contains("pub static MODEL: [u8; 114720] = *include_bytes!(\"/nowhere/model.lbssd\");")
    );
    assert!(src.contains(&format!("pub static ROWS: [f32; {}]", QUERIES * EIGENPAIRS)));
    assert!(src.contains(&format!("f32::from_bits({:#010x})", d.rows[17].to_bits())));
    assert!(src.contains(&format!("{:#018x},", d.db[999])));
    let last = d.topk[QUERIES - 1][TOP_K - 1];
    assert!(src.contains(&format!(
        "Match {{ distance: {}, index: {} }}]",
        last.distance, last.index
    )));
}
