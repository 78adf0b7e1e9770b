//! # lbssd-geometry
//!
//! The geometry under lbssd, usable on its own (the trainer, the Python package and the browser's
//! eigensolver build on it): triangle meshes and their file formats ([`mesh`]), the cotangent
//! Laplace–Beltrami operator and lumped mass ([`operators`]), the `k` smallest eigenpairs of
//! `L φ = λ M φ` ([`eigen`]), heat-method geodesics ([`geodesic`]), a mesh's spectrum end to end
//! with its `.spec` format ([`spectrum`]), procedural shapes ([`shapes`]), and map refinement
//! with the orientation cue ([`refine`]: ZoomOut, nearest neighbours, reflection-odd descriptors).
//!
//! Conventions (stated in full in each module): `L` is positive semi-definite, `M` lumped
//! barycentric, shapes are scaled to unit area before their spectrum, eigenvalues ascend and
//! eigenvectors are M-orthonormal with the largest-magnitude entry positive.
//!
//! What this crate may import: `lbssd-core` (its generator), faer, sprs, and nothing of the
//! trainer. It has no CLI, progress bar or plotting dependencies; without the default
//! `parallel` feature it has no threads either and builds for `wasm32-unknown-unknown`
//! (`cargo build -p lbssd-geometry --no-default-features --target wasm32-unknown-unknown`).
//! Long loops (eigensolver, geodesics) poll [`interrupt`]'s flag, so a host can stop them, and
//! the eigensolver reports how far it is to [`progress`]'s reporter, when a host installs one.
#![deny(missing_docs)]

mod clock;
mod cols;
pub mod eigen;
pub mod geodesic;
pub mod interrupt;
pub mod mesh;
pub mod operators;
mod par;
pub mod progress;
pub mod refine;
pub mod shapes;
pub mod spectrum;
mod vec3;
