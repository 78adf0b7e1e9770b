//! # lbssd-fuzz
//!
//! Fuzz targets for every reader of untrusted bytes in lbssd and for the core's encoder and
//! matcher with arbitrary dimensions, plus a deterministic mutation harness that runs on stable
//! Rust without instrumentation.
//!
//! - [`targets`]: one `fn(&[u8])` per target. A target panics only when it finds a bug: a reader
//!   that panicked, an `Ok` result that breaks a documented invariant (index out of range, a
//!   non-finite value, a round trip that changes the data, a matcher disagreeing with brute
//!   force). Binary formats with checksums are tried twice, as given and with the checksum (and
//!   the sizes it covers) repaired, so mutations reach the decoder behind the CRC.
//! - [`mutate`]: a byte-level mutator (bit flips, interesting integers, numeric-token swaps for
//!   the text formats, splices) driven by `lbssd_core::SplitMix64`, so a run is a function of its
//!   seed and iteration count.
//! - [`seeds`]: the seed corpus, generated (procedural shapes and synthetic models; never the
//!   licensed data), written to `fuzz/corpus/<target>/` by `lbssd-fuzz seed-corpus`.
//!
//! The coverage-guided runs use libFuzzer through `cargo fuzz` on the stable toolchain with
//! `--sanitizer none` (`fuzz/libfuzzer/`, outside the workspace because it needs instrumentation
//! flags); its targets call the functions in [`targets`]. `fuzz/README.md` has the commands.
#![deny(missing_docs)]

pub mod harness;
pub mod mutate;
pub mod seeds;
pub mod targets;

/// A fuzz target: its name (also its corpus folder) and the function that checks one input.
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// Name, e.g. `mesh_off`; `fuzz/corpus/<name>/` holds its seeds.
    pub name: &'static str,
    /// Checks one input; panics only on a bug.
    pub run: fn(&[u8]),
    /// Whether the inputs are text (the mutator then also swaps numeric tokens).
    pub text: bool,
    /// Largest input the mutator produces for this target, in bytes.
    pub max_len: usize,
}

/// Every target, in a fixed order.
pub const TARGETS: &[Target] = &[
    Target {
        name: "mesh_off",
        run: targets::mesh_off,
        text: true,
        max_len: 16 << 10,
    },
    Target {
        name: "mesh_obj",
        run: targets::mesh_obj,
        text: true,
        max_len: 16 << 10,
    },
    Target {
        name: "mesh_ply",
        run: targets::mesh_ply,
        text: true,
        max_len: 16 << 10,
    },
    Target {
        name: "model",
        run: targets::model,
        text: false,
        max_len: 64 << 10,
    },
    Target {
        name: "spectrum",
        run: targets::spectrum,
        text: false,
        max_len: 16 << 10,
    },
    Target {
        name: "codes",
        run: targets::codes,
        text: false,
        max_len: 16 << 10,
    },
    Target {
        name: "encode",
        run: targets::encode,
        text: false,
        max_len: 8 << 10,
    },
    Target {
        name: "matching",
        run: targets::matching,
        text: false,
        max_len: 8 << 10,
    },
];

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}
