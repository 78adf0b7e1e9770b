//! End-to-end tests across crates live in this package's `[[test]]` targets (`core_roundtrip`:
//! a model trained and exported by the trainer, read and run by `lbssd-core`). Cargo needs a
//! library or binary target in every package; this one is empty.
#![deny(missing_docs)]
