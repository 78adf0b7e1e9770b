//! Encoding: what turns a shape's spectrum into per-vertex descriptors and matches them.
//!
//! - [`descriptors`]: the geometry vector of Eq. 5, HKS and WKS (pyFM conventions), LSH;
//! - [`features`]: the one definition of a model's input vector (geometry vector + WKS block);
//! - [`codes`]: one shape's binary codes, the **bit-exact** encoder (through `lbssd-core`) and
//!   matching; [`batch`]: the fast batched encoder (fewer than 0.1% of bits may differ);
//! - [`fastmatch`] (the `lbssd-fastmatch` crate, re-exported): SIMD Hamming top-1 / top-k,
//!   identical to `lbssd-core`'s matchers;
//! - [`isa`]: the CPU and instruction set this process runs with (`LBSSD_ISA=avx2` hides
//!   AVX-512 from it, so one machine can run both sets of SIMD paths);
//! - [`tanh`]: the vectorisable `tanh` shared with training.
//!
//! May import: `lbssd-core`, `lbssd-geometry` (via `crate::geometry`), `lbssd-fastmatch`,
//! nothing else of this crate (learning, formats, evaluation and cli build on it).

pub mod batch;
pub mod codes;
pub mod descriptors;
pub mod features;
pub mod isa;
pub mod tanh;

pub use lbssd_fastmatch as fastmatch;
