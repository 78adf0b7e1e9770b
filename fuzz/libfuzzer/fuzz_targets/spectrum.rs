#![no_main]
//! libFuzzer entry of `lbssd_fuzz::targets::spectrum`.
libfuzzer_sys::fuzz_target!(|data: &[u8]| lbssd_fuzz::targets::spectrum(data));
