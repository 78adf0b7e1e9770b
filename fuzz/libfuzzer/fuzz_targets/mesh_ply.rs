#![no_main]
//! libFuzzer entry of `lbssd_fuzz::targets::mesh_ply`.
libfuzzer_sys::fuzz_target!(|data: &[u8]| lbssd_fuzz::targets::mesh_ply(data));
