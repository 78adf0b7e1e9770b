//! # lbssd-geometry-wasm
//!
//! The browser's geometry: [`lbssd_geometry`] built for `wasm32-unknown-unknown` without its
//! `parallel` feature, behind a thin `extern "C"` layer that `web/geometry.mjs` drives from a
//! Web Worker. It parses a person's OBJ/OFF/PLY file ([`lbssd_geometry::mesh::parse_named`],
//! the CLI's parser and error texts), builds the unit-area cotangent operators and computes the
//! `k` smallest eigenpairs exactly as `lbssd spectrum` does on one thread (same code, same
//! default [`EigenParams`]), reporting the eigensolver's progress through an imported function,
//! and refines a correspondence from the core module's codes exactly as `lbssd correspond` does
//! ([`lbssd_geometry::refine::mapping::correspond`], the function the CLI calls, with its
//! defaults: the orientation cue, ZoomOut 20 → 120 step 5, except that the iterations run on
//! 2,000 farthest points of A, [`lbssd_geometry::refine::zoomout::BROWSER_SAMPLES`], rather
//! than on every vertex).
//!
//! ## Conventions of every export
//! - **Numbers.** Addresses, lengths and counts are `i32`/`usize` (`usize` is 32 bits on
//!   wasm32); statistics are `f64`.
//! - **Memory.** JS asks for a byte buffer with [`geo_alloc`], writes into the
//!   module's memory at the returned address, passes it to an export, and frees it with
//!   [`geo_free`]. Exports accept only addresses of live buffers and lengths that fit them.
//!   Results (positions, faces, eigenvalues, rows) stay owned by their shape: JS reads them in
//!   place at the address an accessor returns, valid until the shape is released or the next
//!   call that may grow memory (JS rebuilds its views after every call).
//! - **Errors.** A fallible export returns `-1` (or `0` for an address); [`geo_error_ptr`] /
//!   [`geo_error_len`] then hold the UTF-8 message until the next call, in the words of the
//!   `lbssd` command line (`name: line 7: vertex index 9 is out of range …`).
//! - **Shapes** and **maps** are objects named by handles `≥ 1` and freed with [`geo_release`].
//! - **Progress.** During [`geo_spectrum`] and [`geo_correspond`] the module calls the import
//!   `lbssd.progress(stage, done, total, converged, wanted, restarts)` (all `i32`, see
//!   [`lbssd_geometry::progress`]; stage 3 is ZoomOut). The import must not call back into the
//!   module. Neither export polls for cancellation (the page has one thread per module):
//!   the host cancels by terminating the worker, as `web/demo.mjs` does.
//!
//! ## Layouts
//! Positions `f32` `n × 3` (the file's units, file order); faces `u32` `f × 3`; eigenvalues
//! `f64` `k`, ascending, of the unit-area shape; rows `f32` `n × k` **row-major** (vertex `v`'s
//! `k` entries at `v·k`): the M-orthonormal eigenvectors with the crate's sign rule, rounded to
//! `f32` — the layout `lbssd_core` (and `web/lbssd.mjs`'s `loadSpectrum`) encodes. Codes:
//! `bits / 8` bytes per vertex, the core's serialised order. Maps: `u32` per vertex of A, the
//! 0-based index of its image on B (`lbssd correspond`'s `map.txt`).
//!
//! The only `unsafe` is the call of the imported progress function (wasm32 only).
#![deny(missing_docs)]
#![deny(unsafe_code)]

pub mod state;

pub use state::{MapStat, Stat, State, MAX_FILE_BYTES, MAX_VERTICES};

use std::cell::RefCell;

thread_local! {
    /// The module's one state (wasm32-unknown-unknown runs one thread).
    static STATE: RefCell<State> = RefCell::new(State::default());
}

/// Runs `f` on the module state. Exports never call each other, and the progress import must
/// not re-enter the module, so the state is never borrowed twice.
fn with_state<R>(f: impl FnOnce(&mut State) -> R) -> R {
    STATE.with(|s| f(&mut s.borrow_mut()))
}

/// Forwards a progress report to the host (the imported `lbssd.progress`).
fn forward_progress(p: &lbssd_geometry::progress::Progress) {
    let n = |x: usize| i32::try_from(x).unwrap_or(i32::MAX);
    #[cfg(target_arch = "wasm32")]
    {
        #[link(wasm_import_module = "lbssd")]
        extern "C" {
            fn progress(
                stage: i32,
                done: i32,
                total: i32,
                converged: i32,
                wanted: i32,
                restarts: i32,
            );
        }
        // SAFETY: `progress` is a host function taking six i32 by value; it reads no module
        // memory and does not re-enter the module (documented contract of the import).
        #[allow(unsafe_code)]
        unsafe {
            progress(
                p.stage.code() as i32,
                n(p.done),
                n(p.total),
                n(p.converged),
                n(p.wanted),
                n(p.restarts),
            );
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    let _ = (n, p);
}

// `#[no_mangle]` is what the `unsafe_code` lint objects to (exported symbols could clash at
// link time); this module is the only place with such symbols, and none dereferences a pointer.
#[allow(unsafe_code)]
mod exports {
    use super::{forward_progress, with_state, MapStat, Stat};
    use lbssd_geometry::refine::mapping::CorrespondParams;

    fn count(v: usize) -> i32 {
        i32::try_from(v).unwrap_or(-1)
    }

    /// Allocates a zero-filled, 8-byte-aligned buffer of `bytes` bytes; returns its address, or
    /// 0 when memory cannot grow.
    #[no_mangle]
    pub extern "C" fn geo_alloc(bytes: usize) -> usize {
        with_state(|s| s.alloc(bytes).unwrap_or(0))
    }

    /// Frees a buffer from [`geo_alloc`]; 0, or -1 for an address that is not a live buffer.
    #[no_mangle]
    pub extern "C" fn geo_free(addr: usize) -> i32 {
        with_state(|s| s.free(addr).map_or(-1, |()| 0))
    }

    /// Address of the last error's UTF-8 message.
    #[no_mangle]
    pub extern "C" fn geo_error_ptr() -> usize {
        with_state(|s| s.error.as_ptr() as usize)
    }

    /// Length in bytes of the last error's message (0 after a success).
    #[no_mangle]
    pub extern "C" fn geo_error_len() -> usize {
        with_state(|s| s.error.len())
    }

    /// Live buffers and shapes together (leak checks).
    #[no_mangle]
    pub extern "C" fn geo_live_count() -> i32 {
        with_state(|s| count(s.live()))
    }

    /// The largest vertex count [`geo_mesh_parse`] accepts ([`crate::MAX_VERTICES`]).
    #[no_mangle]
    pub extern "C" fn geo_max_vertices() -> i32 {
        count(crate::MAX_VERTICES)
    }

    /// Parses the first `len` bytes of buffer `data` as the mesh file called by the UTF-8 name
    /// in the first `name_len` bytes of buffer `name` (its extension picks the format, else the
    /// first bytes do). Returns a shape handle, or -1 (the message is the CLI's).
    #[no_mangle]
    pub extern "C" fn geo_mesh_parse(data: usize, len: usize, name: usize, name_len: usize) -> i32 {
        with_state(|s| s.mesh_parse((data, len), (name, name_len)).unwrap_or(-1))
    }

    /// Vertex count (`what` = 0) or face count (1) of a shape, or -1.
    #[no_mangle]
    pub extern "C" fn geo_mesh_count(shape: i32, what: u32) -> i32 {
        with_state(|s| s.mesh_count(shape, what).map_or(-1, count))
    }

    /// Address of a shape's `f32` positions (`n × 3`), or 0.
    #[no_mangle]
    pub extern "C" fn geo_mesh_positions(shape: i32) -> usize {
        with_state(|s| s.mesh_positions(shape).unwrap_or(0))
    }

    /// Address of a shape's `u32` triangles (`f × 3`), or 0.
    #[no_mangle]
    pub extern "C" fn geo_mesh_faces(shape: i32) -> usize {
        with_state(|s| s.mesh_faces(shape).unwrap_or(0))
    }

    /// Address of the shape's reader warnings (UTF-8, one per line; what `lbssd spectrum`
    /// prints as `warning:` lines), or 0.
    #[no_mangle]
    pub extern "C" fn geo_mesh_warnings_ptr(shape: i32) -> usize {
        with_state(|s| s.warnings(shape).map_or(0, |w| w.0))
    }

    /// Length in bytes of the warnings text, or -1.
    #[no_mangle]
    pub extern "C" fn geo_mesh_warnings_len(shape: i32) -> i32 {
        with_state(|s| s.warnings(shape).map_or(-1, |w| count(w.1)))
    }

    /// Half `half` (0 = low 32 bits, 1 = high) of the shape's mesh checksum
    /// ([`lbssd_geometry::spectrum::mesh_checksum`], the one `.spec` files store), as `i32` bits.
    #[no_mangle]
    pub extern "C" fn geo_mesh_checksum(shape: i32, half: u32) -> i32 {
        with_state(|s| {
            s.checksum(shape).map_or(0, |c| {
                let w = if half == 0 {
                    c as u32
                } else {
                    (c >> 32) as u32
                };
                i32::from_ne_bytes(w.to_ne_bytes())
            })
        })
    }

    /// Builds the shape's operators and computes its `k` smallest eigenpairs (the defaults of
    /// `lbssd spectrum -k K`, one thread), reporting progress through the import. 0, or -1.
    #[no_mangle]
    pub extern "C" fn geo_spectrum(shape: i32, k: usize) -> i32 {
        lbssd_geometry::progress::set_reporter(Some(forward_progress));
        let r = with_state(|s| s.spectrum(shape, k).map_or(-1, |()| 0));
        lbssd_geometry::progress::set_reporter(None);
        r
    }

    /// Address of the shape's `k` `f64` eigenvalues, or 0 before [`geo_spectrum`].
    #[no_mangle]
    pub extern "C" fn geo_spectrum_values(shape: i32) -> usize {
        with_state(|s| s.spectrum_values(shape).unwrap_or(0))
    }

    /// Address of the shape's `n × k` `f32` rows (row-major), or 0 before [`geo_spectrum`].
    #[no_mangle]
    pub extern "C" fn geo_spectrum_rows(shape: i32) -> usize {
        with_state(|s| s.spectrum_rows(shape).unwrap_or(0))
    }

    /// A statistic of the shape's spectrum ([`Stat`] code `what`), or NaN.
    #[no_mangle]
    pub extern "C" fn geo_spectrum_stat(shape: i32, what: u32) -> f64 {
        with_state(|s| {
            Stat::from_code(what)
                .and_then(|w| s.spectrum_stat(shape, w))
                .unwrap_or(f64::NAN)
        })
    }

    /// The eigenpairs each shape's spectrum needs for [`geo_correspond`] with a model of
    /// `model_eigenpairs` (`lbssd correspond`'s: `max(120, model_eigenpairs)`), or -1.
    #[no_mangle]
    pub extern "C" fn geo_refine_eigenpairs(model_eigenpairs: usize) -> i32 {
        count(CorrespondParams::default().eigenpairs(model_eigenpairs))
    }

    /// The correspondence `A → B` of shapes `a`, `b` (both with a spectrum of at least
    /// [`geo_refine_eigenpairs`] pairs) from their codes (buffers `codes_a`, `codes_b` of
    /// `codes_*_len` bytes: `bits / 8` per vertex, the core's order), as `lbssd correspond`
    /// computes it; `cue` 1: with the orientation cue (the CLI's default), 0: without
    /// (`--no-orientation`). Reports ZoomOut's progress through the import. Returns a map
    /// handle, or -1 (the message names the file: inconsistently oriented faces in the CLI's
    /// words, too few eigenpairs, codes of the wrong size).
    // Eight plain numbers are the FFI's natural shape here (two handles, two buffers, width,
    // flag); a struct would have to be written into module memory first.
    #[allow(clippy::too_many_arguments)]
    #[no_mangle]
    pub extern "C" fn geo_correspond(
        a: i32,
        b: i32,
        codes_a: usize,
        codes_a_len: usize,
        codes_b: usize,
        codes_b_len: usize,
        bits: usize,
        cue: u32,
    ) -> i32 {
        lbssd_geometry::progress::set_reporter(Some(forward_progress));
        let r = with_state(|s| {
            s.correspond(
                (a, b),
                [(codes_a, codes_a_len), (codes_b, codes_b_len)],
                bits,
                cue != 0,
            )
            .unwrap_or(-1)
        });
        lbssd_geometry::progress::set_reporter(None);
        r
    }

    /// Entries of a map (vertices of A), or -1.
    #[no_mangle]
    pub extern "C" fn geo_map_len(map: i32) -> i32 {
        with_state(|s| s.map_len(map).map_or(-1, count))
    }

    /// Address of a map's `u32` entries: the refined map (`which` = 0) or the initial map of
    /// the codes and the cue (1); 0 on error.
    #[no_mangle]
    pub extern "C" fn geo_map_entries(map: i32, which: u32) -> usize {
        with_state(|s| s.map_entries(map, which).unwrap_or(0))
    }

    /// A map's orientation statistic ([`MapStat`] code `what`), or NaN.
    #[no_mangle]
    pub extern "C" fn geo_map_stat(map: i32, what: u32) -> f64 {
        with_state(|s| {
            MapStat::from_code(what)
                .and_then(|w| s.map_stat(map, w))
                .unwrap_or(f64::NAN)
        })
    }

    /// Releases a shape or a map; 0, or -1 for a handle that is not live.
    #[no_mangle]
    pub extern "C" fn geo_release(shape: i32) -> i32 {
        with_state(|s| s.release(shape).map_or(-1, |()| 0))
    }
}

pub use exports::*;
