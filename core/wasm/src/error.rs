//! The export layer's error: a stable numeric code for JS plus a message.

use crate::msg;
use alloc::string::String;
use lbssd_core::Error as CoreError;

/// Numeric error codes returned by `lbssd_error_code` (stable: `web/lbssd.mjs` names them).
///
/// 1–10 mirror [`lbssd_core::Error`]'s variants; 20 and above are the export layer's own.
pub mod code {
    /// No error since the last successful call.
    pub const OK: i32 = 0;
    /// [`lbssd_core::Error::Truncated`]: the model file ended early.
    pub const TRUNCATED: i32 = 1;
    /// [`lbssd_core::Error::BadMagic`]: not a model file.
    pub const BAD_MAGIC: i32 = 2;
    /// [`lbssd_core::Error::UnsupportedVersion`]: a model format version this build cannot read.
    pub const UNSUPPORTED_VERSION: i32 = 3;
    /// [`lbssd_core::Error::ChecksumMismatch`]: the model file is corrupted.
    pub const CHECKSUM_MISMATCH: i32 = 4;
    /// [`lbssd_core::Error::Malformed`]: the model payload does not decode.
    pub const MALFORMED: i32 = 5;
    /// [`lbssd_core::Error::InvalidModel`]: a model field is out of range.
    pub const INVALID_MODEL: i32 = 6;
    /// [`lbssd_core::Error::DimensionMismatch`], or a length that does not fit the model or the
    /// other inputs.
    pub const DIMENSION_MISMATCH: i32 = 7;
    /// [`lbssd_core::Error::NonFinite`]: a NaN or infinite input value.
    pub const NON_FINITE: i32 = 8;
    /// [`lbssd_core::Error::CapacityExceeded`]: an output too small or a count too large.
    pub const CAPACITY_EXCEEDED: i32 = 9;
    /// [`lbssd_core::Error::Empty`]: an input that needs at least one element is empty.
    pub const EMPTY: i32 = 10;
    /// A core error this layer does not know (the core's enum is `#[non_exhaustive]`).
    pub const OTHER_CORE: i32 = 11;
    /// A model or spectrum handle that does not exist (never issued, or released).
    pub const BAD_HANDLE: i32 = 20;
    /// A pointer that is not the start of a live buffer from `lbssd_alloc`, or a length past its end.
    pub const BAD_BUFFER: i32 = 21;
    /// The module could not grow its memory for an allocation.
    pub const OUT_OF_MEMORY: i32 = 22;
    /// An argument out of its documented range (descriptor width, `k`, aliased outputs).
    pub const BAD_ARGUMENT: i32 = 23;
}

/// A failure of an export: the numeric code JS sees and the message it throws.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExportError {
    /// One of the constants in [`code`].
    pub code: i32,
    /// Human-readable explanation, one line.
    pub message: String,
}

impl ExportError {
    /// An error with the given code and message.
    pub fn new(code: i32, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
    /// [`code::BAD_HANDLE`].
    pub fn bad_handle(what: &str, handle: i32) -> Self {
        Self::new(
            code::BAD_HANDLE,
            msg![
                "no ",
                what,
                " with handle ",
                handle,
                " (never loaded, or released)"
            ],
        )
    }
    /// [`code::BAD_BUFFER`].
    pub fn bad_buffer(message: impl Into<String>) -> Self {
        Self::new(code::BAD_BUFFER, message)
    }
    /// [`code::BAD_ARGUMENT`].
    pub fn bad_argument(message: impl Into<String>) -> Self {
        Self::new(code::BAD_ARGUMENT, message)
    }
    /// [`code::DIMENSION_MISMATCH`] with a message naming the input.
    pub fn dimension(message: impl Into<String>) -> Self {
        Self::new(code::DIMENSION_MISMATCH, message)
    }
    /// A core error with `context` (what was being done) in front of a message that says what
    /// the core's `Display` says (written here without `core::fmt`, see [`crate::text`]).
    pub fn core(context: &str, e: CoreError) -> Self {
        let (code, text) = match e {
            CoreError::Truncated { needed, available } => (
                code::TRUNCATED,
                msg![
                    "model file truncated: needed ",
                    needed,
                    " bytes, only ",
                    available,
                    " present"
                ],
            ),
            CoreError::BadMagic => (code::BAD_MAGIC, msg!["not an lbssd model file (bad magic)"]),
            CoreError::UnsupportedVersion(v) => (
                code::UNSUPPORTED_VERSION,
                msg![
                    "unsupported model format version ",
                    v,
                    " (this build reads version ",
                    lbssd_core::FORMAT_VERSION,
                    ")"
                ],
            ),
            CoreError::ChecksumMismatch { stored, computed } => (
                code::CHECKSUM_MISMATCH,
                msg![
                    "model file corrupted: CRC-32 stored ",
                    stored,
                    ", computed ",
                    computed
                ],
            ),
            CoreError::Malformed => (
                code::MALFORMED,
                msg!["model payload does not decode (malformed)"],
            ),
            CoreError::InvalidModel(what) => (code::INVALID_MODEL, msg!["invalid model: ", what]),
            CoreError::DimensionMismatch { expected, found } => (
                code::DIMENSION_MISMATCH,
                msg!["dimension mismatch: expected ", expected, ", found ", found],
            ),
            CoreError::NonFinite => (code::NON_FINITE, msg!["input contains NaN or infinity"]),
            CoreError::CapacityExceeded { capacity, needed } => (
                code::CAPACITY_EXCEEDED,
                msg![
                    "capacity exceeded: ",
                    needed,
                    " needed, ",
                    capacity,
                    " available"
                ],
            ),
            CoreError::Empty => (code::EMPTY, msg!["input is empty"]),
            _ => (code::OTHER_CORE, msg!["unknown core error"]),
        };
        Self::new(code, msg![context, ": ", text])
    }
}

/// `Result` with [`ExportError`].
pub type Result<T> = core::result::Result<T, ExportError>;
