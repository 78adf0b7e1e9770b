#![no_main]
//! libFuzzer entry of `lbssd_fuzz::targets::matching`.
libfuzzer_sys::fuzz_target!(|data: &[u8]| lbssd_fuzz::targets::matching(data));
