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
    let src = d.to_rust_source("/nowhere/model.lbssd", "/nowhere/int8.lbssd");
    assert!(
        src.contains("pub static MODEL: [u8; 114720] = *include_bytes!(\"/nowhere/model.lbssd\");")
    );
    assert!(src.contains(&format!(
        "pub static MODEL_INT8: [u8; {}] = *include_bytes!(\"/nowhere/int8.lbssd\");",
        d.model_int8.len()
    )));
    assert!(src.contains(&format!("{:#018x},", d.db_int8[999])));
    assert!(src.contains(&format!("pub static ROWS: [f32; {}]", QUERIES * EIGENPAIRS)));
    assert!(src.contains(&format!("f32::from_bits({:#010x})", d.rows[17].to_bits())));
    assert!(src.contains(&format!("{:#018x},", d.db[999])));
    let last = d.topk[QUERIES - 1][TOP_K - 1];
    assert!(src.contains(&format!(
        "Match {{ distance: {}, index: {} }}]",
        last.distance, last.index
    )));
}

#[test]
fn the_int8_model_is_lbssd_quantize_of_the_f32_model() {
    let d = generate();
    // The same bytes `lbssd quantize` writes (the trainer's export), format v2, all int8.
    assert_eq!(
        d.model_int8,
        lbssd_trainer::formats::model::quantize_bytes(&d.model).unwrap()
    );
    let m = lbssd_core::Model::from_bytes(&d.model_int8).unwrap();
    assert_eq!(m.format_version(), 2);
    assert!(m.layers().iter().all(|l| l.weights.is_int8()));
    let f = lbssd_core::Model::from_bytes(&d.model).unwrap();
    assert_eq!(f.format_version(), 1);
    // Quantising changes some bits but keeps most: the descriptors stay close to f32.
    let changed: u32 =
        d.db.iter()
            .zip(&d.db_int8)
            .map(|(a, b)| (a ^ b).count_ones())
            .sum();
    assert!(
        changed > 0 && changed < 64 * DB_LEN as u32 / 50,
        "{changed} bits"
    );
    // The int8 expected results are the int8 database's brute force.
    for (q, code) in d.int8_codes.iter().enumerate() {
        let mut all: Vec<Match> = d
            .db_int8
            .iter()
            .enumerate()
            .map(|(i, c)| Match {
                distance: (code ^ c).count_ones(),
                index: i as u32,
            })
            .collect();
        all.sort();
        assert_eq!(d.int8_top1[q], all[0], "query {q}");
        assert_eq!(d.int8_topk[q][..], all[..TOP_K], "query {q}");
    }
}

#[test]
fn a_model_file_that_does_not_fit_is_refused_and_one_that_fits_is_used() {
    use lbssd_firmware_sim::testdata::{generate_for, ModelChoice};
    let d = generate();
    let again = generate_for(&ModelChoice::File(d.model.clone())).unwrap();
    assert_eq!(
        again, d,
        "a model file gives the same data as the same random model"
    );
    assert!(generate_for(&ModelChoice::File(b"LBSSDMDL".to_vec()))
        .unwrap_err()
        .contains("model file"));
    assert!(generate_for(&ModelChoice::Random { wks_energies: 101 }).is_err());
}
