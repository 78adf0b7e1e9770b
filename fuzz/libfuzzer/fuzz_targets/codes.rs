#![no_main]
//! libFuzzer entry of `lbssd_fuzz::targets::codes`.
libfuzzer_sys::fuzz_target!(|data: &[u8]| lbssd_fuzz::targets::codes(data));
