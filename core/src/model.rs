//! The `.lbssd` model file: format, zero-copy decoding, validation and writing.
//!
//! # Layout (format version 1)
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `LBSSDMDL` |
//! | 8 | 2 | format version, `u16` little-endian ([`FORMAT_VERSION`]) |
//! | 10 | 2 | flags, `u16` LE, must be 0 (reserved) |
//! | 12 | 4 | payload length in bytes, `u32` LE |
//! | 16 | 4 | CRC-32 (ISO-HDLC, the zlib/PNG CRC) of the payload, `u32` LE |
//! | 20 | n | payload: a [`Model`] in postcard encoding |
//!
//! The payload is, in postcard's encoding (varint integers, `f32` as 4 little-endian bytes, byte
//! strings as a varint length then the bytes): `bits: u16`, `eigenpairs: u16`, the
//! [`SplineTable`] (`bases: u16`, `origin: f32`, `spacing: f32`), the [`Normalization`] (tag 0 =
//! none; tag 1 = z-score, then `mean` and `inv_std` as byte strings of `bases` little-endian
//! `f32`), then the layers (a varint count, then per [`Layer`]: `inputs: u16`, `outputs: u16`,
//! [`Activation`] tag, `weights` as a byte string of `outputs × inputs` little-endian `f32` in
//! row-major order — row `o` holds the weights into output `o` — and `bias` as a byte string of
//! `outputs` little-endian `f32`). Nothing may follow the payload.
//!
//! Decoding borrows every weight array from the input buffer: a model can sit in flash and be
//! used in place. `f32` values are read with `f32::from_le_bytes`, so the buffer needs no
//! alignment and the format is the same on every host.
//!
//! # Versioning
//! The version changes whenever the payload's meaning or layout changes; a reader rejects every
//! version it was not built for with [`Error::UnsupportedVersion`] rather than guess.

use crate::error::{Error, Result};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The 8 bytes every model file starts with.
pub const MAGIC: [u8; 8] = *b"LBSSDMDL";
/// The model format version this build reads and writes.
pub const FORMAT_VERSION: u16 = 1;
/// Size of the fixed header before the postcard payload.
pub const HEADER_LEN: usize = 20;
/// Largest number of layers (weight matrices) a model may have.
pub const MAX_LAYERS: usize = 4;
/// Largest width of any layer, of the geometry vector (`m`) and of the output (`r`).
pub const MAX_WIDTH: usize = 256;
/// Largest number of eigenpairs `s` a model may consume.
pub const MAX_EIGENPAIRS: usize = 4096;
/// The descriptor widths `r` a model may produce.
pub const SUPPORTED_BITS: [u16; 6] = [16, 32, 64, 128, 192, 256];

const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// CRC-32 (ISO-HDLC: the zlib / PNG / gzip CRC) of `bytes`, as stored in the model header.
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// A borrowed array of little-endian `f32` values: the zero-copy form of every weight vector.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct F32Le<'a>(&'a [u8]);

impl<'a> F32Le<'a> {
    /// Wraps little-endian bytes.
    ///
    /// # Errors
    /// [`Error::InvalidModel`] when the length is not a multiple of 4.
    pub fn new(bytes: &'a [u8]) -> Result<Self> {
        if bytes.len().is_multiple_of(4) {
            Ok(F32Le(bytes))
        } else {
            Err(Error::InvalidModel(
                "f32 array length is not a multiple of 4",
            ))
        }
    }
    /// Number of `f32` values.
    pub fn len(&self) -> usize {
        self.0.len() / 4
    }
    /// `true` when the array holds no value.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Value `i`, or `None` past the end.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<f32> {
        let (words, _) = self.0.as_chunks::<4>();
        words.get(i).map(|w| f32::from_le_bytes(*w))
    }
    /// The values in order.
    #[inline(always)]
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        let (words, _) = self.0.as_chunks::<4>();
        words.iter().map(|w| f32::from_le_bytes(*w))
    }
    /// The raw little-endian bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
}

impl core::fmt::Debug for F32Le<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "F32Le[{} values]", self.len())
    }
}

impl Serialize for F32Le<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for F32Le<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
        let bytes = <&'de [u8]>::deserialize(d)?;
        if !bytes.len().is_multiple_of(4) {
            return Err(serde::de::Error::invalid_length(
                bytes.len(),
                &"a multiple of 4 bytes",
            ));
        }
        Ok(F32Le(bytes))
    }
}

/// The uniform cubic B-spline basis over the eigenvalue axis (the paper's `b(λ)`, Eq. 5).
///
/// Basis `j` (0-based, `j < bases`) starts at knot `t_j = origin + j · spacing` and covers the four
/// knot intervals `[t_j, t_{j+4})`. Eigenvalues are those of the unit-area shape (`L φ = λ M φ`
/// after scaling the mesh to total area 1). The bases sum to one on `[t_3, t_bases]`; the trainer
/// chooses `origin = −3 · spacing` so that this interval starts at 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplineTable {
    /// Number of bases `m` (the geometry vector's length), 4 ..= [`MAX_WIDTH`].
    pub bases: u16,
    /// First knot `t_0`, in unit-area eigenvalue units.
    pub origin: f32,
    /// Knot spacing `h > 0`, in unit-area eigenvalue units.
    pub spacing: f32,
}

/// The input normalisation applied to the L2-normalised geometry vector before the first layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Normalization<'a> {
    /// None: the network sees the L2-normalised geometry vector.
    None,
    /// Per-dimension z-score with training-set statistics: `x_j = (g_j − mean_j) · inv_std_j`.
    ZScore {
        /// Mean of each geometry-vector dimension, `m` values.
        #[serde(borrow)]
        mean: F32Le<'a>,
        /// Reciprocal standard deviation of each dimension, `m` values.
        #[serde(borrow)]
        inv_std: F32Le<'a>,
    },
}

/// A layer's nonlinearity `φ` (Eq. 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `φ(s) = s`.
    Identity,
    /// `φ(s) = tanh(s)`.
    Tanh,
    /// `φ(s) = max(0, s)`.
    Relu,
}

impl Activation {
    /// Applies the nonlinearity to one value.
    #[inline(always)]
    pub fn apply(self, s: f32) -> f32 {
        match self {
            Activation::Identity => s,
            Activation::Tanh => libm::tanhf(s),
            Activation::Relu => {
                if s > 0.0 {
                    s
                } else {
                    0.0
                }
            }
        }
    }
}

/// One fully connected layer: `h' = φ(W h + b)` (Eq. 6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layer<'a> {
    /// Input width.
    pub inputs: u16,
    /// Output width.
    pub outputs: u16,
    /// The nonlinearity. On the last layer it does not change the bits: bit `i` is the sign of
    /// the pre-activation, and every supported `φ` keeps that sign (Relu maps `s ≤ 0` to 0, and
    /// `0` is bit 0).
    pub activation: Activation,
    /// `outputs × inputs` weights, row-major (row `o` feeds output `o`).
    #[serde(borrow)]
    pub weights: F32Le<'a>,
    /// `outputs` biases.
    #[serde(borrow)]
    pub bias: F32Le<'a>,
}

/// A decoded, validated model. Borrows its weights from the bytes it was decoded from.
///
/// Construct it with [`Model::from_bytes`] (a file) or [`Model::new`] (the trainer's export);
/// both check every field, so every `Model` value satisfies the documented ranges and an encoder
/// built on it never sees inconsistent dimensions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model<'a> {
    bits: u16,
    eigenpairs: u16,
    spline: SplineTable,
    #[serde(borrow)]
    normalization: Normalization<'a>,
    #[serde(borrow)]
    layers: heapless::Vec<Layer<'a>, MAX_LAYERS>,
}

fn all_finite(a: &F32Le<'_>) -> bool {
    a.iter().all(f32::is_finite)
}

impl<'a> Model<'a> {
    /// Builds and validates a model from its parts.
    ///
    /// - `bits`: descriptor width `r`, one of [`SUPPORTED_BITS`].
    /// - `eigenpairs`: `s`, the number of eigenpairs per shape the model consumes, 1 ..= [`MAX_EIGENPAIRS`].
    /// - `layers`: 1 ..= [`MAX_LAYERS`]; the first takes `spline.bases` inputs, each next one takes
    ///   the previous one's outputs, the last has `bits` outputs; every width ≤ [`MAX_WIDTH`].
    ///
    /// # Errors
    /// [`Error::InvalidModel`] naming the first field out of range; [`Error::NonFinite`] when a
    /// weight, bias, normalisation value or spline parameter is NaN or infinite.
    pub fn new(
        bits: u16,
        eigenpairs: u16,
        spline: SplineTable,
        normalization: Normalization<'a>,
        layers: &[Layer<'a>],
    ) -> Result<Self> {
        let layers = heapless::Vec::from_slice(layers)
            .map_err(|_| Error::InvalidModel("more than MAX_LAYERS layers"))?;
        let model = Model {
            bits,
            eigenpairs,
            spline,
            normalization,
            layers,
        };
        model.validate()?;
        Ok(model)
    }

    fn validate(&self) -> Result<()> {
        if !SUPPORTED_BITS.contains(&self.bits) {
            return Err(Error::InvalidModel(
                "bits must be 16, 32, 64, 128, 192 or 256",
            ));
        }
        if self.eigenpairs == 0 || usize::from(self.eigenpairs) > MAX_EIGENPAIRS {
            return Err(Error::InvalidModel("eigenpairs out of range"));
        }
        let m = usize::from(self.spline.bases);
        if !(4..=MAX_WIDTH).contains(&m) {
            return Err(Error::InvalidModel("spline bases out of 4..=MAX_WIDTH"));
        }
        if !self.spline.origin.is_finite() || !self.spline.spacing.is_finite() {
            return Err(Error::NonFinite);
        }
        if self.spline.spacing <= 0.0 {
            return Err(Error::InvalidModel("spline spacing must be positive"));
        }
        if let Normalization::ZScore { mean, inv_std } = &self.normalization {
            if mean.len() != m || inv_std.len() != m {
                return Err(Error::InvalidModel(
                    "normalisation length differs from spline bases",
                ));
            }
            if !all_finite(mean) || !all_finite(inv_std) {
                return Err(Error::NonFinite);
            }
        }
        let first = self
            .layers
            .first()
            .ok_or(Error::InvalidModel("model has no layers"))?;
        if usize::from(first.inputs) != m {
            return Err(Error::InvalidModel(
                "first layer inputs differ from spline bases",
            ));
        }
        let mut width = m;
        for layer in &self.layers {
            let (i, o) = (usize::from(layer.inputs), usize::from(layer.outputs));
            if i != width {
                return Err(Error::InvalidModel(
                    "layer inputs differ from previous outputs",
                ));
            }
            if o == 0 || o > MAX_WIDTH {
                return Err(Error::InvalidModel("layer outputs out of 1..=MAX_WIDTH"));
            }
            if layer.weights.len() != i * o {
                return Err(Error::InvalidModel("weight count is not outputs × inputs"));
            }
            if layer.bias.len() != o {
                return Err(Error::InvalidModel("bias count is not outputs"));
            }
            if !all_finite(&layer.weights) || !all_finite(&layer.bias) {
                return Err(Error::NonFinite);
            }
            width = o;
        }
        if width != usize::from(self.bits) {
            return Err(Error::InvalidModel("last layer outputs differ from bits"));
        }
        Ok(())
    }

    /// Decodes and validates a model file, borrowing the weights from `bytes` (zero copy).
    ///
    /// # Errors
    /// [`Error::BadMagic`], [`Error::Truncated`], [`Error::UnsupportedVersion`],
    /// [`Error::ChecksumMismatch`], [`Error::Malformed`] (payload does not decode, or bytes follow
    /// it), and the errors of [`Model::new`] for out-of-range fields.
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self> {
        let magic_len = bytes.len().min(MAGIC.len());
        if bytes.get(..magic_len) != MAGIC.get(..magic_len) {
            return Err(Error::BadMagic);
        }
        let (header, _) = bytes
            .split_first_chunk::<HEADER_LEN>()
            .ok_or(Error::Truncated {
                needed: HEADER_LEN,
                available: bytes.len(),
            })?;
        let version = u16::from_le_bytes([header[8], header[9]]);
        if version != FORMAT_VERSION {
            return Err(Error::UnsupportedVersion(version));
        }
        if u16::from_le_bytes([header[10], header[11]]) != 0 {
            return Err(Error::InvalidModel("reserved header flags are not zero"));
        }
        let payload_len = u32::from_le_bytes([header[12], header[13], header[14], header[15]]);
        let payload_len = usize::try_from(payload_len).map_err(|_| Error::Malformed)?;
        let stored = u32::from_le_bytes([header[16], header[17], header[18], header[19]]);
        let end = HEADER_LEN
            .checked_add(payload_len)
            .ok_or(Error::Malformed)?;
        let payload = bytes.get(HEADER_LEN..end).ok_or(Error::Truncated {
            needed: end,
            available: bytes.len(),
        })?;
        if bytes.len() > end {
            return Err(Error::Malformed);
        }
        let computed = crc32(payload);
        if computed != stored {
            return Err(Error::ChecksumMismatch { stored, computed });
        }
        let (model, rest): (Model<'a>, &[u8]) =
            postcard::take_from_bytes(payload).map_err(|_| Error::Malformed)?;
        if !rest.is_empty() {
            return Err(Error::Malformed);
        }
        model.validate()?;
        Ok(model)
    }

    /// Size in bytes of the file [`Model::write`] produces.
    pub fn encoded_len(&self) -> usize {
        // The size flavour cannot fail for these types (no maps, no unknown-length sequences).
        HEADER_LEN
            + postcard::serialize_with_flavor(self, postcard::ser_flavors::Size::default())
                .unwrap_or(0)
    }

    /// Writes the model file (header + payload) to the start of `out`; returns the used prefix.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `out` is shorter than [`Model::encoded_len`].
    pub fn write<'o>(&self, out: &'o mut [u8]) -> Result<&'o mut [u8]> {
        let needed = self.encoded_len();
        let capacity = out.len();
        let file = out
            .get_mut(..needed)
            .ok_or(Error::CapacityExceeded { capacity, needed })?;
        let (header, body) = file
            .split_first_chunk_mut::<HEADER_LEN>()
            .ok_or(Error::CapacityExceeded { capacity, needed })?;
        let payload_len = postcard::to_slice(self, body)
            .map_err(|_| Error::CapacityExceeded { capacity, needed })?
            .len();
        let payload = body.get(..payload_len).ok_or(Error::Malformed)?;
        let crc = crc32(payload);
        let len = u32::try_from(payload_len).map_err(|_| Error::CapacityExceeded {
            capacity: u32::MAX as usize,
            needed: payload_len,
        })?;
        let (m, v, l, c) = (
            MAGIC,
            FORMAT_VERSION.to_le_bytes(),
            len.to_le_bytes(),
            crc.to_le_bytes(),
        );
        *header = [
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], v[0], v[1], 0, 0, l[0], l[1], l[2],
            l[3], c[0], c[1], c[2], c[3],
        ];
        Ok(file)
    }

    /// Descriptor width `r` in bits.
    pub fn bits(&self) -> usize {
        usize::from(self.bits)
    }
    /// Number of eigenpairs `s` per shape the model consumes (eigenvalues and row length).
    pub fn eigenpairs(&self) -> usize {
        usize::from(self.eigenpairs)
    }
    /// The spline table.
    pub fn spline(&self) -> SplineTable {
        self.spline
    }
    /// The input normalisation.
    pub fn normalization(&self) -> &Normalization<'a> {
        &self.normalization
    }
    /// The layers, input first.
    pub fn layers(&self) -> &[Layer<'a>] {
        &self.layers
    }
    /// The widest layer input or output (the scratch size an encoder needs per vector).
    pub fn max_width(&self) -> usize {
        self.layers
            .iter()
            .map(|l| usize::from(l.inputs.max(l.outputs)))
            .max()
            .unwrap_or(0)
    }
    /// A one-line human-readable description, for example
    /// `lbssd model v1: 64 bits, 300 eigenpairs, 150 bases (origin -72.3, spacing 24.1), z-score, 150-100-80-64 tanh/tanh/tanh`.
    pub fn summary(&self) -> Summary<'_, 'a> {
        Summary(self)
    }
}

/// Display adapter returned by [`Model::summary`].
pub struct Summary<'m, 'a>(&'m Model<'a>);

impl core::fmt::Display for Summary<'_, '_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let m = self.0;
        write!(
            f,
            "lbssd model v{FORMAT_VERSION}: {} bits, {} eigenpairs, {} bases (origin {}, spacing {}), {}, ",
            m.bits,
            m.eigenpairs,
            m.spline.bases,
            m.spline.origin,
            m.spline.spacing,
            match m.normalization {
                Normalization::None => "no normalisation",
                Normalization::ZScore { .. } => "z-score",
            }
        )?;
        write!(f, "{}", m.spline.bases)?;
        for l in &m.layers {
            write!(f, "-{}", l.outputs)?;
        }
        for (i, l) in m.layers.iter().enumerate() {
            let sep = if i == 0 { " " } else { "/" };
            let name = match l.activation {
                Activation::Identity => "identity",
                Activation::Tanh => "tanh",
                Activation::Relu => "relu",
            };
            write!(f, "{sep}{name}")?;
        }
        Ok(())
    }
}
