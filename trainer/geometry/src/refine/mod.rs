//! Map refinement: turning a rough pointwise correspondence (nearest descriptors) into a smooth
//! dense map, and telling left from right.
//!
//! - [`zoomout()`]: ZoomOut-style iterative spectral upsampling (Melzi et al. 2019): functional
//!   map from the pointwise map with the mass matrix, pointwise map from the functional map by
//!   nearest neighbours, the basis growing from `k_start` to `k_end` ([`ZoomOutParams`]);
//!   optionally with extra columns in every search ([`Cue`]).
//! - [`fmap`]: a functional map fitted from descriptors (descriptor preservation and Laplacian
//!   commutativity, [`fit_descriptor_fmap`]) and the pointwise map it induces, a start for
//!   [`zoomout()`].
//!   [`fit_fmap_with_operators`] adds operator-commutativity terms (the orientation-preserving
//!   term of Ren et al. 2018) with the operators of [`spectral_ops`].
//! - [`consistency`]: ground-truth-free scores of a pair of maps `A → B`, `B → A` (cycle
//!   error, coverage, orthogonality), by which [`correspond`] can choose among starts.
//! - [`collection`]: maps across a collection of shapes, each pair's own map checked against
//!   its routes through the other shapes and the one most routes agree with kept
//!   ([`collection::correspond_collection`]).
//! - [`knn`]: the nearest-neighbour search (blocked brute force on faer's GEMM, [`PointSet`]).
//! - [`local`]: the local search of ZoomOut's late steps (near each previous image on B's mesh,
//!   [`Neighbours`]), when [`ZoomOutParams::local_from`] asks for it.
//! - [`orientation`]: consistent face orientation ([`check_orientation`]), reflection-odd
//!   descriptors ([`odd_descriptors`]) and the orientation of a map's triangles
//!   ([`map_orientation`]).
//! - [`mapping`]: the whole pipeline from descriptors to a checked dense map ([`correspond`]:
//!   initial map with the orientation cue, ZoomOut, mirror check), shared by `lbssd
//!   correspond`, Python and the browser.
//!
//! Map direction everywhere: a map `A → B` is one 0-based index into B per vertex of A.
//! Builds for `wasm32-unknown-unknown` without the `parallel` feature (the only parallel loop,
//! over blocks of queries, goes through the crate's `par` module).

pub mod collection;
pub mod consistency;
pub mod fmap;
pub mod knn;
pub mod local;
pub mod mapping;
pub mod orientation;
pub mod spectral_ops;
pub mod zoomout;

pub use fmap::{
    fit_descriptor_fmap, fit_energy, fit_fmap_with_operators, pointwise_from_fmap, FitInputs,
    FmapFit, OperatorPair, MAX_COUPLED_K,
};
pub use knn::{nearest_rows, PointSet};
pub use local::Neighbours;
pub use mapping::{
    correspond, signs_from_bytes, CorrespondParams, Correspondence, MapError, MapShape,
    OrientationCue, Start,
};
pub use orientation::{
    check_orientation, map_orientation, odd_descriptors, MapOrientation, OddParams,
    OrientationError, OrientationReport,
};
pub use zoomout::{zoomout, zoomout_with, Cue, Refined, SpectralShape, ZoomOutParams};

/// Why a refinement could not run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RefineError {
    /// The iteration schedule is impossible (see the message).
    #[error("refinement schedule: {0}")]
    Schedule(String),
    /// `k_end` exceeds the eigenpairs available.
    #[error("refinement needs {needed} eigenpairs of each shape, but only {have} are available")]
    BasisTooSmall {
        /// `k_end`.
        needed: usize,
        /// The smaller of the two shapes' eigenpair counts.
        have: usize,
    },
    /// An input has the wrong length.
    #[error("{what}: expected {expected} entries, found {found}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Found.
        found: usize,
    },
    /// The initial map names a vertex B does not have.
    #[error("initial map: vertex {vertex} of A maps to {index}, but B has {vertices} vertices")]
    IndexOutOfRange {
        /// The vertex of A.
        vertex: usize,
        /// Its image.
        index: u32,
        /// B's vertex count.
        vertices: usize,
    },
    /// The least-squares fit of the functional map is singular (too few distinct samples).
    #[error("functional map of size {k} is singular on {samples} samples")]
    Singular {
        /// Basis size.
        k: usize,
        /// Samples.
        samples: usize,
    },
    /// Stopped by [`crate::interrupt::request`].
    #[error("interrupted")]
    Interrupted,
}
