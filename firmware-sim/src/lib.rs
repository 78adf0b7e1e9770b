//! # lbssd-firmware-sim
//!
//! Descriptor matching on a microcontroller (Cortex-M4F, 512 KiB flash, 64 KiB RAM), as one
//! `no_std`, allocation-free loop shared by two builds:
//!
//! - the bare-metal firmware in `firmware-sim/mcu/` (`thumbv7em-none-eabihf`, run under QEMU's
//!   `mps2-an386` machine), which holds the model, the database and the test vectors in flash;
//! - the host simulation (`cargo test -p lbssd-firmware-sim`), which runs the same [`app::run`]
//!   with the same fixed buffers ([`app::Workspace`]), a global allocator that fails, and a thread
//!   stack of the firmware's stack budget.
//!
//! The firmware runs two models on the same inputs: an `f32` model and its int8 quantisation
//! (format v2, [`lbssd_core::Model::quantized`]), both through `lbssd-core`. The test data (by
//! default a random 150-100-80-64 model with `s = 300`, or a trained model file; a plausible
//! spectrum, a database of [`limits::DB_LEN`] descriptors per model and [`limits::QUERIES`] query
//! rows) and the expected results are made on the host by [`testdata`] with `lbssd-core`
//! (feature `gen`, which needs `std`).
//!
//! ## Modules
//! - [`limits`]: the memory budget and the problem sizes, as named constants.
//! - [`app`]: the firmware loop: parse the model, spline taps, encode, match, compare, report.
//! - [`naive`]: the textbook `count_ones` matcher, kept as the cost baseline.
//! - [`sliced`]: a bit-sliced database and a top-1 search over it without popcount.
//! - [`line`](mod@line): a fixed-size line buffer for slow output channels (semihosting).
//! - [`testdata`] (feature `gen`): the deterministic test data and the expected results.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

#[cfg(any(feature = "gen", test))]
extern crate std;

pub mod app;
pub mod limits;
pub mod line;
pub mod naive;
pub mod sliced;
#[cfg(feature = "gen")]
pub mod testdata;
