//! The crate's one error type.

use core::fmt;

/// Everything that can go wrong in `lbssd-core`. No function of this crate panics on any input:
/// each failure is one of these variants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// A model file ended early: `needed` bytes were required, `available` were present.
    Truncated {
        /// Bytes the decoder needed.
        needed: usize,
        /// Bytes the input held.
        available: usize,
    },
    /// The first 8 bytes are not the model magic `LBSSDMDL`: not a model file.
    BadMagic,
    /// The file's format version is not one this build reads (it reads [`crate::FORMAT_VERSION`]).
    UnsupportedVersion(u16),
    /// The CRC-32 stored in the header does not match the payload: the file is corrupted.
    ChecksumMismatch {
        /// CRC-32 stored in the file header.
        stored: u32,
        /// CRC-32 computed over the payload bytes.
        computed: u32,
    },
    /// The payload passed its checksum but does not decode as a model (bad varint, unknown enum
    /// tag, or bytes left over after the model).
    Malformed,
    /// The payload decoded, but a field is out of its documented range; the text names it.
    InvalidModel(&'static str),
    /// An input's length does not match what the model or the other inputs require.
    DimensionMismatch {
        /// The length that was required.
        expected: usize,
        /// The length that was given.
        found: usize,
    },
    /// An input value (eigenvalue, eigenvector entry, weight) is NaN or infinite.
    NonFinite,
    /// An output buffer or a fixed-capacity container is too small.
    CapacityExceeded {
        /// Capacity that was available.
        capacity: usize,
        /// Capacity that was needed.
        needed: usize,
    },
    /// An input that must hold at least one element is empty (for example a match database).
    Empty,
    /// The spectrum cannot define the WKS: fewer than two distinct eigenvalues above
    /// [`crate::wks::WKS_MIN_EIGENVALUE`] (so the energy range is empty), or an energy's weights
    /// underflow to zero.
    DegenerateSpectrum,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Truncated { needed, available } => write!(
                f,
                "model file truncated: needed {needed} bytes, only {available} present"
            ),
            Error::BadMagic => f.write_str("not an lbssd model file (bad magic)"),
            Error::UnsupportedVersion(v) => write!(
                f,
                "unsupported model format version {v} (this build reads versions {} to {})",
                crate::model::MIN_FORMAT_VERSION,
                crate::FORMAT_VERSION
            ),
            Error::ChecksumMismatch { stored, computed } => write!(
                f,
                "model file corrupted: CRC-32 stored {stored:#010x}, computed {computed:#010x}"
            ),
            Error::Malformed => f.write_str("model payload does not decode (malformed)"),
            Error::InvalidModel(what) => write!(f, "invalid model: {what}"),
            Error::DimensionMismatch { expected, found } => {
                write!(f, "dimension mismatch: expected {expected}, found {found}")
            }
            Error::NonFinite => f.write_str("input contains NaN or infinity"),
            Error::CapacityExceeded { capacity, needed } => {
                write!(
                    f,
                    "capacity exceeded: {needed} needed, {capacity} available"
                )
            }
            Error::Empty => f.write_str("input is empty"),
            Error::DegenerateSpectrum => f.write_str(
                "spectrum cannot define the WKS: fewer than two distinct eigenvalues above 1e-5",
            ),
        }
    }
}

impl core::error::Error for Error {}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
