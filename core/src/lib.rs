#![doc = include_str!("../README.md")]
//!
//! ## A model built by hand
//!
//! ```
//! use lbssd_core::{Activation, Layer, Model, Normalization, SplineTable, SplineTap, F32Le};
//! // A toy model: 4 spline bases, 2 eigenpairs, one 4 → 16 layer with weights (o+1)·(i−1.5).
//! let w: Vec<u8> = (0..16 * 4)
//!     .flat_map(|k| (((k / 4) as f32 + 1.0) * ((k % 4) as f32 - 1.5)).to_le_bytes())
//!     .collect();
//! let b = [0u8; 16 * 4];
//! let layer = Layer { inputs: 4, outputs: 16, activation: Activation::Tanh,
//!     weights: F32Le::new(&w)?.into(), bias: F32Le::new(&b)? };
//! let spline = SplineTable { bases: 4, origin: -3.0, spacing: 1.0 };
//! let model = Model::new(16, 2, spline, Normalization::None, &[layer])?;
//!
//! let mut taps = [SplineTap::default(); 2];
//! let taps = model.spectrum_basis(&[0.0, 0.9], &mut taps)?;
//! let code: u16 = model.encode(taps, &[0.5, -0.25])?;
//! // g ≈ (0.0417, 0.1805, 0.0827, 0.0076) before normalising: more weight on the
//! // bases below 1.5 than above, so every output (o+1)·Σ(i−1.5)·g_i is negative.
//! assert_eq!(code, 0);
//! # Ok::<(), lbssd_core::Error>(())
//! ```
//!
//! ## Modules
//! - [`model`]: the `.lbssd` file format (magic, version 1 or 2, CRC-32, postcard payload),
//!   zero-copy.
//! - [`spline`]: the cubic B-spline spectrum basis (per-shape taps).
//! - [`encode`]: input vector (geometry vector, Eq. 5, and optional WKS), MLP forward
//!   (Eqs. 6–7, `f32` or int8 weights), sign bits (Eq. 8).
//! - [`wks`]: the wave kernel signature input block (format version 2).
//! - [`code`]: descriptor types and the bit order.
//! - [`matching`]: Hamming nearest neighbour, top-k, distance counts, ranks, mutual pairs.
//! - [`rng`]: a deterministic splitmix64 generator for reproducible test vectors and sampling.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]

#[cfg(test)]
extern crate std;

pub mod code;
pub mod encode;
pub mod error;
pub mod matching;
pub mod model;
pub mod rng;
pub mod spline;
pub mod wks;

pub use code::{read_codes, write_codes, Code};
pub use encode::ShapeBasis;
pub use error::{Error, Result};
pub use matching::{
    distance_counts, hamming, mutual_pairs, nearest, nearest_all, rank_of, top_k, Match, Rank,
};
pub use model::{
    crc32, quantize_row, Activation, F32Le, I8s, Layer, Model, Normalization, SplineTable, Weights,
    FORMAT_VERSION, HEADER_LEN, MAGIC, MAX_EIGENPAIRS, MAX_LAYERS, MAX_WIDTH, MIN_FORMAT_VERSION,
    SUPPORTED_BITS,
};
pub use rng::SplitMix64;
pub use spline::{cubic_bspline, SplineTap};
pub use wks::{wks_vector, WksBlock, WksStream, WKS_MIN_EIGENVALUE};
