//! End-to-end tests across crates live in this package's `[[test]]` targets (`core_roundtrip`:
//! a model trained and exported by the trainer, read and run by `lbssd-core`; `web_settings`:
//! the web test's reference map at the page's settings). Cargo needs a library or binary target
//! in every package; this one is empty.
#![deny(missing_docs)]
