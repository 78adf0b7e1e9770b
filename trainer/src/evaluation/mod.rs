//! Evaluation: how well descriptors and maps work, measured as the paper does, and the demos.
//!
//! - [`metrics`]: CMC ranks, tied minima, geodesic-error curves;
//! - [`methods`]: LBSSD, OSSD-LSH, HKS-/WKS-LSH and real HKS/WKS in one framework;
//! - [`dataset`]: the SCAPE / TOSCA layout and ground truth; [`protocol`]: the fixed splits
//!   ([`protocol::Protocol`]); [`prepare`]: cached unit-area spectra of their shapes;
//! - [`manifest`]: a user's own collection for training and evaluation (JSON manifest, `.vts`
//!   template correspondences);
//! - [`geodesics`]: geodesic ground truth of test shapes; [`pair`]: one method on one test pair;
//!   [`runner`]: every method on every test pair ([`runner::run_benchmark`]);
//! - [`mapping`]: dense maps (initial map, ZoomOut refinement, orientation cue) and
//!   [`map_eval`]: their geodesic errors and failure rate; [`map_report`]: their report files;
//! - [`report`]: CSV, markdown and SVG plots; [`correspond`]: colours for a correspondence;
//! - [`demo`]: `lbssd demo` on procedural worms; [`web_demo`]: the browser demo's pack;
//! - [`collection`]: a user's scan collection mesh by mesh (shards, resumable atomic outputs).
//!
//! May import: `crate::geometry`, `crate::encoding`, `crate::learning`, `crate::formats`; never
//! `crate::cli`.

pub mod collection;
pub mod correspond;
pub mod dataset;
pub mod demo;
pub mod error;
pub mod geodesics;
pub mod manifest;
pub mod map_eval;
pub mod map_report;
pub mod mapping;
pub mod methods;
pub mod metrics;
pub mod pair;
pub mod prepare;
pub mod protocol;
pub mod report;
pub mod runner;
pub mod web_demo;

pub use error::ExperimentError;
