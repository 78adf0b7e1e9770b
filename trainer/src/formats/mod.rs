//! Formats: every file lbssd writes or reads besides meshes' own parsers, and how it is put on
//! disk.
//!
//! - [`atomic`]: every output goes to a temporary file and is renamed into place when complete;
//!   jobs with several outputs commit them together ([`atomic::Transaction`]);
//! - [`spec`] (`.spec` spectra; layout in `lbssd_geometry::spectrum::file`), [`numpy`] (`.npy`,
//!   `.npz`), [`model`] (`.lbssd` files and int8 quantisation), [`codes`] (`.codes`),
//!   [`web_pack`] (`.lbssdweb`), [`mesh`] (OFF and PLY files), [`correspondence`] (`corr.txt`).
//!
//! May import: `crate::geometry`, `crate::encoding`, `crate::learning` (the types it stores);
//! never evaluation or cli.

pub mod atomic;
pub mod codes;
pub mod correspondence;
pub mod mesh;
pub mod model;
pub mod numpy;
pub mod spec;
pub mod web_pack;
