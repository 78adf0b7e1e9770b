//! End-to-end tests across crates live in this package's `[[test]]` targets; this library only
//! hosts helpers they share.
#![deny(missing_docs)]
