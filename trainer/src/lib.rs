//! # lbssd-trainer
//!
//! The host (std) side of lbssd: training of the binary descriptor network, evaluation, the file
//! formats, and the `lbssd` command-line tool. The no_std encoder and Hamming matcher live in
//! [`lbssd_core`]; meshes, operators, spectra and geodesics in [`geometry`] (the
//! `lbssd-geometry` crate, re-exported). This crate produces the model files `lbssd-core` reads.
//!
//! The crate is grouped by concern, one folder each; a folder imports only from the ones listed
//! before it (checked by `tests/layering.rs`):
//!
//! | folder | owns |
//! |---|---|
//! | [`geometry`] (crate `lbssd-geometry`) | mesh I/O, operators, eigensolver, geodesics, spectra, procedural shapes |
//! | [`encoding`] | descriptors (geometry vector, HKS, WKS, LSH), model inputs, codes, the batched encoder, SIMD matching |
//! | [`learning`] | network, loss, optimisers, training loop, pair sampling, recipes, the trained model |
//! | [`formats`] | atomic file output, `.spec`/`.npy`/`.npz`, `.lbssd`, `.codes`, `.lbssdweb`, meshes and correspondences on disk |
//! | [`evaluation`] | metrics, methods, protocols, datasets, the experiment runner, reports, correspondences, the demos |
//! | [`cli`] | the `lbssd` command line: arguments, progress UI, exit codes, one module per subcommand, benchmarks |
#![deny(missing_docs)]

pub use lbssd_geometry as geometry;

pub mod cli;
pub mod encoding;
pub mod evaluation;
pub mod formats;
pub mod learning;
