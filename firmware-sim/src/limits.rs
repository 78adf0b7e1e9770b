//! The memory budget of the target device and the sizes of the firmware's problem.
//!
//! The budget numbers are the same as the named sizes in `firmware-sim/mcu/memory.x` (a test
//! checks that they agree); the linker enforces them for the firmware.

/// Flash of the target device: 512 KiB.
pub const FLASH_BYTES: usize = 512 * 1024;
/// RAM of the target device: 64 KiB (static data, then the stack).
pub const RAM_BYTES: usize = 64 * 1024;
/// The least stack the linker script leaves after the statics (`MIN_STACK` in `memory.x`); the
/// host simulation runs the loop on a thread of this size.
pub const MIN_STACK_BYTES: usize = 16 * 1024;

/// Eigenpairs per shape, `s`: the length of an eigenvector row and of the spectrum.
pub const EIGENPAIRS: usize = 300;
/// Layer widths of the test model: `m = 150` spline bases, then 100, 80 and `r = 64` outputs.
pub const LAYER_SIZES: [u16; 4] = [150, 100, 80, 64];
/// Reference descriptors in the database.
pub const DB_LEN: usize = 1000;
/// Query vertices encoded and matched per run.
pub const QUERIES: usize = 32;
/// Length of each top-k list.
pub const TOP_K: usize = 5;
/// Largest number of WKS energies `E` of a model the firmware runs (its streamed WKS state,
/// `s + E` `f64`, is a fixed buffer of the workspace; the default recipe's `E` is 100).
pub const MAX_WKS_ENERGIES: usize = 100;
