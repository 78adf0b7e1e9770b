//! # lbssd-wasm
//!
//! The thin `extern "C"` layer that puts [`lbssd_core`] into a browser or Node: build it with
//! `cargo build --release --target wasm32-unknown-unknown` in this directory (or `web/build.sh`)
//! and load it with `web/lbssd.mjs`. No wasm-bindgen: every export takes and returns plain `i32`
//! (addresses and lengths are `usize`, which is `i32` in the wasm32 ABI).
//!
//! ## Conventions of every export
//! - **Memory.** JS asks for a buffer with [`lbssd_alloc`] (zero-filled, 8-byte aligned), writes
//!   into the module's memory at the returned address, passes that address to the other exports,
//!   and frees it with [`lbssd_free`]. Exports accept only addresses of live buffers and check
//!   every length against the buffer: a wrong address or size is an error, never a stray access.
//!   Memory can grow during any call, so JS must rebuild its typed-array views after each call.
//! - **Errors.** A fallible export returns `-1` on failure (or `0` from [`lbssd_alloc`]);
//!   [`lbssd_error_code`] (see [`error::code`]) and [`lbssd_error_message_ptr`] /
//!   [`lbssd_error_message_len`] (UTF-8) then describe the failure until the next call. A
//!   success clears them. Nothing panics on input; a failed call leaves objects unchanged.
//! - **Handles.** Models and spectra are objects held by the module, named by handles `≥ 1`
//!   and freed with [`lbssd_release`].
//! - **Layouts** are those of [`state`]: little-endian `f32` eigenvalues and row-major rows,
//!   descriptors in the core's serialised bit order (`r/8` bytes each), `u32` match outputs.
//!
//! `no_std` with `alloc`: the crate brings its own small allocator and panic handler
//! (`rt`, wasm32 only) so that the module stays within its 64 KiB budget. `unsafe` appears only
//! there and in the one accessor of the global state, each block with its safety argument.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]
#![deny(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic
    )
)]

extern crate alloc;
// Host builds (clippy, `cargo build` for the host) link std for its allocator and panic handler;
// the module itself is built for wasm32 with `rt`'s.
#[cfg(all(not(target_arch = "wasm32"), not(test)))]
extern crate std;

pub mod error;
#[macro_use]
pub mod text;
#[cfg(all(target_arch = "wasm32", not(test)))]
#[allow(unsafe_code)]
mod rt;
pub mod state;

pub use error::{code, ExportError};
pub use state::{State, MAX_TOP_K};

use core::cell::UnsafeCell;

/// The module's one [`State`].
struct Global(UnsafeCell<State>);

// SAFETY: wasm32-unknown-unknown runs the module on one thread, so `STATE` is never shared
// between threads. (Host builds exist only for unit tests, which use `State` values directly.)
#[allow(unsafe_code)]
unsafe impl Sync for Global {}

static STATE: Global = Global(UnsafeCell::new(State::new()));

/// Runs `f` on the module state.
#[allow(unsafe_code)]
fn with_state<R>(f: impl FnOnce(&mut State) -> R) -> R {
    // SAFETY: single-threaded (see `Global`), and no export calls another export or re-enters
    // `with_state`, so this is the only reference to the state while `f` runs.
    f(unsafe { &mut *STATE.0.get() })
}

fn count(v: usize) -> i32 {
    i32::try_from(v).unwrap_or(-1)
}

// `#[no_mangle]` is what the `unsafe_code` lint objects to here (an exported symbol could clash
// with another of the same name at link time). This module is the only place with such symbols;
// none of them dereferences a raw pointer or contains an `unsafe` block.
#[allow(unsafe_code)]
mod exports {
    use super::{count, with_state};

    /// Allocates a zero-filled, 8-byte-aligned buffer of at least `bytes` bytes in the module's
    /// memory; returns its address, or `0` when memory cannot grow (error code
    /// [`crate::code::OUT_OF_MEMORY`]).
    #[no_mangle]
    pub extern "C" fn lbssd_alloc(bytes: usize) -> usize {
        with_state(|s| {
            let r = s.alloc(bytes);
            let mut addr = 0;
            s.finish(r, |a| {
                addr = a;
                0
            });
            addr
        })
    }

    /// Frees the buffer at `addr` (from [`lbssd_alloc`]). Returns 0, or -1 for an address that
    /// is not a live buffer.
    #[no_mangle]
    pub extern "C" fn lbssd_free(addr: usize) -> i32 {
        with_state(|s| {
            let r = s.free(addr);
            s.finish(r, |()| 0)
        })
    }

    /// Number of live buffers and objects together (for leak checks).
    #[no_mangle]
    pub extern "C" fn lbssd_live_count() -> i32 {
        with_state(|s| count(s.live_buffers() + s.live_objects()))
    }

    /// Code of the last failed call ([`crate::code`]), 0 after a success.
    #[no_mangle]
    pub extern "C" fn lbssd_error_code() -> i32 {
        with_state(|s| s.error_code)
    }

    /// Address of the last error's UTF-8 message (valid until the next call).
    #[no_mangle]
    pub extern "C" fn lbssd_error_message_ptr() -> usize {
        with_state(|s| s.error_message.as_ptr() as usize)
    }

    /// Length in bytes of the last error's message.
    #[no_mangle]
    pub extern "C" fn lbssd_error_message_len() -> usize {
        with_state(|s| s.error_message.len())
    }

    /// Validates a `.lbssd` model file in the first `len` bytes of buffer `addr` and keeps a copy
    /// (the buffer stays the caller's). Returns the model handle, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_model_load(addr: usize, len: usize) -> i32 {
        with_state(|s| {
            let r = s.model_load(addr, len);
            s.finish(r, |h| h)
        })
    }

    /// One dimension of a model: `what` = 0 bits `r`, 1 eigenpairs `s`, 2 spline bases `m`,
    /// 3 layer count. Returns it, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_model_dim(model: i32, what: usize) -> i32 {
        with_state(|s| {
            let r = s.model_dims(model).and_then(|d| {
                d.get(what).copied().ok_or_else(|| {
                    crate::ExportError::bad_argument(crate::msg![
                        "model dimension ",
                        what,
                        " is not 0..=3"
                    ])
                })
            });
            s.finish(r, count)
        })
    }

    /// Output width of layer `layer` (0 = first) of a model, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_model_layer_outputs(model: i32, layer: usize) -> i32 {
        with_state(|s| {
            let r = s.model_layer_outputs(model, layer);
            s.finish(r, count)
        })
    }

    /// Loads a spectrum (copied): `eig_count` `f32` eigenvalues in buffer `eig_addr`, and
    /// `rows_count` `f32` row values (`vertices × eig_count`, row-major) in buffer `rows_addr`.
    /// Every value must be finite. Returns the spectrum handle, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_spectrum_load(
        eig_addr: usize,
        eig_count: usize,
        rows_addr: usize,
        rows_count: usize,
    ) -> i32 {
        with_state(|s| {
            let r = s.spectrum_load(eig_addr, eig_count, rows_addr, rows_count);
            s.finish(r, |h| h)
        })
    }

    /// Number of vertices of a spectrum, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_spectrum_vertices(spectrum: i32) -> i32 {
        with_state(|s| {
            let r = s.spectrum_dims(spectrum);
            s.finish(r, |[n, _]| count(n))
        })
    }

    /// Encodes every vertex of `spectrum` with `model` into buffer `out_addr` (`n · r/8` bytes,
    /// vertex order). Returns `n`, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_encode(model: i32, spectrum: i32, out_addr: usize) -> i32 {
        with_state(|s| {
            let r = s.encode(model, spectrum, out_addr);
            s.finish(r, count)
        })
    }

    /// Top-1 Hamming matching of `q_count` `bits`-bit queries (buffer `q_addr`) against
    /// `db_count` database descriptors (buffer `db_addr`): `q_count` `u32` indices into
    /// `index_addr` and `u32` distances into `distance_addr`. Ties go to the lowest index.
    /// Returns 0, or -1.
    #[no_mangle]
    pub extern "C" fn lbssd_match(
        bits: usize,
        q_addr: usize,
        q_count: usize,
        db_addr: usize,
        db_count: usize,
        index_addr: usize,
        distance_addr: usize,
    ) -> i32 {
        with_state(|s| {
            let r = s.nearest(
                bits,
                (q_addr, q_count),
                (db_addr, db_count),
                index_addr,
                distance_addr,
            );
            s.finish(r, |()| 0)
        })
    }

    /// Top-k Hamming matching (`1 ≤ k ≤ 16`, [`crate::MAX_TOP_K`]): `q_count × k'` indices and distances, row-major,
    /// best first, with `k' = min(k, db_count)`. Returns `k'`, or -1.
    #[no_mangle]
    #[allow(clippy::too_many_arguments)]
    pub extern "C" fn lbssd_top_k(
        bits: usize,
        k: usize,
        q_addr: usize,
        q_count: usize,
        db_addr: usize,
        db_count: usize,
        index_addr: usize,
        distance_addr: usize,
    ) -> i32 {
        with_state(|s| {
            let r = s.top_k(
                bits,
                k,
                (q_addr, q_count),
                (db_addr, db_count),
                index_addr,
                distance_addr,
            );
            s.finish(r, count)
        })
    }

    /// Releases a model or a spectrum. Returns 0, or -1 for a handle that is not live.
    #[no_mangle]
    pub extern "C" fn lbssd_release(handle: i32) -> i32 {
        with_state(|s| {
            let r = s.release(handle);
            s.finish(r, |()| 0)
        })
    }

    /// CRC-32 (ISO-HDLC, the zlib CRC) of the first `len` bytes of buffer `addr`, as the bits of
    /// an `i32`; check [`lbssd_error_code`] to tell a failure from a CRC of `0xFFFFFFFF`.
    #[no_mangle]
    pub extern "C" fn lbssd_crc32(addr: usize, len: usize) -> i32 {
        with_state(|s| {
            let r = s.crc32(addr, len);
            s.finish(r, |c| i32::from_ne_bytes(c.to_ne_bytes()))
        })
    }
}

pub use exports::*;
