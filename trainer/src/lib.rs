//! # lbssd-trainer
//!
//! The host (std) side of lbssd: triangle-mesh I/O, the cotangent Laplace–Beltrami operator and
//! lumped mass matrix, the generalised eigenproblem `L φ = λ M φ`, geodesic distances, training
//! of the binary descriptor network, evaluation, and the `lbssd` command-line tool.
//!
//! The no_std encoder and Hamming matcher live in [`lbssd_core`]; this crate produces the model
//! files that `lbssd-core` reads.
#![deny(missing_docs)]

pub mod atomic;
pub mod batch_encode;
pub mod bench;
pub mod codes;
pub mod correspond;
pub mod dataset;
pub mod demo;
pub mod demo_shapes;
pub mod descriptors;
pub mod eigen;
pub mod eval;
pub mod experiment;
pub mod export;
pub mod fastmatch;
pub mod features;
pub mod geodesic;
pub mod interrupt;
pub mod jobs;
pub mod mesh;
pub mod methods;
pub mod nn;
pub mod operators;
pub mod pairs;
pub mod protocol;
pub mod report;
pub mod shapes;
pub mod spectrum_file;
pub mod train;
pub mod web_pack;

pub use lbssd_core as core_api;
