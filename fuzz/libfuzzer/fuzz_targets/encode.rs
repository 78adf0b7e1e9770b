#![no_main]
//! libFuzzer entry of `lbssd_fuzz::targets::encode`.
libfuzzer_sys::fuzz_target!(|data: &[u8]| lbssd_fuzz::targets::encode(data));
