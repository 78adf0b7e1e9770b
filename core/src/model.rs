//! The `.lbssd` model file: format, zero-copy decoding, validation and writing.
//!
//! # Header (every version)
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `LBSSDMDL` |
//! | 8 | 2 | format version, `u16` little-endian (1 or 2; [`FORMAT_VERSION`] is the newest) |
//! | 10 | 2 | flags, `u16` LE, must be 0 (reserved) |
//! | 12 | 4 | payload length in bytes, `u32` LE |
//! | 16 | 4 | CRC-32 (ISO-HDLC, the zlib/PNG CRC) of the payload, `u32` LE |
//! | 20 | n | payload: the model in postcard encoding (below) |
//!
//! Postcard's encoding: varint integers, `f32` as 4 little-endian bytes, byte strings as a varint
//! length then the bytes, an `Option` as tag 0 (none) or tag 1 then the value, an enum as a
//! varint variant tag then its fields. Nothing may follow the payload.
//!
//! # Payload, version 1
//! `bits: u16`, `eigenpairs: u16`, the [`SplineTable`] (`bases: u16`, `origin: f32`,
//! `spacing: f32`), the [`Normalization`] (tag 0 = none; tag 1 = z-score, then `mean` and
//! `inv_std` as byte strings of `bases` little-endian `f32`), then the layers (a varint count,
//! then per layer: `inputs: u16`, `outputs: u16`, [`Activation`] tag (0 identity, 1 tanh,
//! 2 relu), `weights` as a byte string of `outputs × inputs` little-endian `f32` in row-major
//! order — row `o` holds the weights into output `o` — and `bias` as a byte string of `outputs`
//! little-endian `f32`).
//!
//! # Payload, version 2
//! Version 2 adds an optional WKS input block and optional int8 weights:
//! `bits`, `eigenpairs`, the [`SplineTable`] as in version 1; then the WKS block as an
//! `Option<`[`WksBlock`]`>` (tag 0 = none; tag 1 then `energies: u16`); then the
//! [`Normalization`], whose arrays now hold `m + E` values (the whole input vector); then the
//! layers, each `inputs`, `outputs`, activation tag, then the weights as a [`Weights`] enum —
//! tag 0 = `f32` (one byte string of `outputs × inputs` LE `f32`, row-major as in version 1),
//! tag 1 = int8 (a byte string of `outputs` LE `f32` per-row scales, then a byte string of
//! `outputs × inputs` two's-complement `i8`, row-major, each in `-127 ..= 127`) — and the `bias`
//! byte string of `outputs` LE `f32`.
//!
//! The network's input is the **input vector** of width `m + E` (`E = 0` without a WKS block):
//! the L2-normalised geometry vector (`m` values, Eq. 5) followed by the `E` WKS values of
//! [`crate::wks`]. The z-score covers all `m + E` values and the first layer has `m + E` inputs.
//!
//! Int8 weights are symmetric, per output row: `w_oi ≈ scale_o · q_oi`, see [`Weights::Int8`]
//! and [`crate::encode`] for how the encoder evaluates them.
//!
//! Decoding borrows every weight array from the input buffer: a model can sit in flash and be
//! used in place. `f32` values are read with `f32::from_le_bytes`, so the buffer needs no
//! alignment and the format is the same on every host.
//!
//! # Versioning
//! The version changes whenever the payload's meaning or layout changes; a reader rejects every
//! version it was not built for with [`Error::UnsupportedVersion`] rather than guess. This build
//! reads versions 1 and 2. [`Model::write`] writes the oldest version that can hold the model:
//! version 1 when it has no WKS block and only `f32` weights (so older readers still load it),
//! version 2 otherwise ([`Model::format_version`]).

use crate::error::{Error, Result};
use crate::wks::WksBlock;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The 8 bytes every model file starts with.
pub const MAGIC: [u8; 8] = *b"LBSSDMDL";
/// The newest model format version this build reads and writes.
pub const FORMAT_VERSION: u16 = 2;
/// The oldest model format version this build reads.
pub const MIN_FORMAT_VERSION: u16 = 1;
/// Size of the fixed header before the postcard payload.
pub const HEADER_LEN: usize = 20;
/// Largest number of layers (weight matrices) a model may have.
pub const MAX_LAYERS: usize = 4;
/// Largest width of any layer, of the input vector (`m + E`) and of the output (`r`).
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

/// A borrowed array of `i8` values (two's complement bytes): the zero-copy form of int8 weights.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct I8s<'a>(&'a [u8]);

impl<'a> I8s<'a> {
    /// Wraps two's-complement bytes (any length).
    pub fn new(bytes: &'a [u8]) -> Self {
        I8s(bytes)
    }
    /// Number of values.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// `true` when the array holds no value.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Value `i`, or `None` past the end.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<i8> {
        self.0.get(i).map(|b| i8::from_le_bytes([*b]))
    }
    /// The values in order.
    #[inline(always)]
    pub fn iter(&self) -> impl Iterator<Item = i8> + 'a {
        self.0.iter().map(|b| i8::from_le_bytes([*b]))
    }
    /// The raw bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
}

impl core::fmt::Debug for I8s<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "I8s[{} values]", self.len())
    }
}

impl Serialize for I8s<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for I8s<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
        Ok(I8s(<&'de [u8]>::deserialize(d)?))
    }
}

/// The input normalisation applied to the input vector (the L2-normalised geometry vector, then
/// the WKS block if any) before the first layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Normalization<'a> {
    /// None: the network sees the input vector as it is.
    None,
    /// Per-dimension z-score with training-set statistics: `x_j = (g_j − mean_j) · inv_std_j`.
    ZScore {
        /// Mean of each input dimension, `m + E` values.
        #[serde(borrow)]
        mean: F32Le<'a>,
        /// Reciprocal standard deviation of each input dimension, `m + E` values.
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

/// A layer's weight matrix (`outputs × inputs`, row-major: row `o` feeds output `o`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Weights<'a> {
    /// Little-endian `f32` weights (the only kind in format version 1).
    F32(#[serde(borrow)] F32Le<'a>),
    /// Symmetric int8 weights with one `f32` scale per output row: `w_oi ≈ scales_o · values_oi`
    /// with `values_oi ∈ −127 ..= 127` (−128 is rejected) and `scales_o ≥ 0` finite. The trainer
    /// quantises with `scales_o = max_i |w_oi| / 127` and rounds `w_oi / scales_o` to the nearest
    /// integer, halves away from zero (a zero row gets scale 0).
    Int8 {
        /// One scale per output row, `outputs` values.
        #[serde(borrow)]
        scales: F32Le<'a>,
        /// `outputs × inputs` quantised weights, row-major.
        #[serde(borrow)]
        values: I8s<'a>,
    },
}

impl<'a> From<F32Le<'a>> for Weights<'a> {
    fn from(w: F32Le<'a>) -> Self {
        Weights::F32(w)
    }
}

impl<'a> Weights<'a> {
    /// The weights in row-major order as `f32` (int8 weights dequantised, `scale_row · q`).
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        let w = *self;
        (0..w.len()).map(move |k| w.get(k).unwrap_or(0.0))
    }
    /// Number of weights (`outputs × inputs` in a valid layer).
    pub fn len(&self) -> usize {
        match self {
            Weights::F32(w) => w.len(),
            Weights::Int8 { values, .. } => values.len(),
        }
    }
    /// `true` when there is no weight.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `true` for int8 weights.
    pub fn is_int8(&self) -> bool {
        matches!(self, Weights::Int8 { .. })
    }
    /// Weight `k` (row-major index) as `f32`: the stored value, or `scale_row · q` for int8 (`row =
    /// k / inputs` with `inputs = len / scales.len()`). `None` past the end.
    pub fn get(&self, k: usize) -> Option<f32> {
        match self {
            Weights::F32(w) => w.get(k),
            Weights::Int8 { scales, values } => {
                let inputs = values.len().checked_div(scales.len())?;
                let scale = scales.get(k.checked_div(inputs)?)?;
                Some(scale * f32::from(values.get(k)?))
            }
        }
    }
    /// Storage of the weight arrays in bytes (values and scales).
    pub fn storage_bytes(&self) -> usize {
        match self {
            Weights::F32(w) => w.bytes().len(),
            Weights::Int8 { scales, values } => scales.bytes().len() + values.len(),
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
    /// `outputs × inputs` weights, row-major (row `o` feeds output `o`), `f32` or int8.
    #[serde(borrow)]
    pub weights: Weights<'a>,
    /// `outputs` biases.
    #[serde(borrow)]
    pub bias: F32Le<'a>,
}

/// A decoded, validated model. Borrows its weights from the bytes it was decoded from.
///
/// Construct it with [`Model::from_bytes`] (a file) or [`Model::new`] / [`Model::with_wks`] (the
/// trainer's export); all check every field, so every `Model` value satisfies the documented
/// ranges and an encoder built on it never sees inconsistent dimensions.
///
/// Its serde form is the version-2 payload.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model<'a> {
    bits: u16,
    eigenpairs: u16,
    spline: SplineTable,
    wks: Option<WksBlock>,
    #[serde(borrow)]
    normalization: Normalization<'a>,
    #[serde(borrow)]
    layers: heapless::Vec<Layer<'a>, MAX_LAYERS>,
}

/// The version-1 layer (`f32` weights only), for reading and writing version-1 files.
#[derive(Serialize, Deserialize)]
struct LayerV1<'a> {
    inputs: u16,
    outputs: u16,
    activation: Activation,
    #[serde(borrow)]
    weights: F32Le<'a>,
    #[serde(borrow)]
    bias: F32Le<'a>,
}

/// The version-1 payload.
#[derive(Serialize, Deserialize)]
struct ModelV1<'a> {
    bits: u16,
    eigenpairs: u16,
    spline: SplineTable,
    #[serde(borrow)]
    normalization: Normalization<'a>,
    #[serde(borrow)]
    layers: heapless::Vec<LayerV1<'a>, MAX_LAYERS>,
}

impl<'a> ModelV1<'a> {
    fn into_model(self) -> Model<'a> {
        let mut layers = heapless::Vec::new();
        for l in self.layers {
            // Both vectors have capacity MAX_LAYERS: this push cannot fail.
            let _ = layers.push(Layer {
                inputs: l.inputs,
                outputs: l.outputs,
                activation: l.activation,
                weights: Weights::F32(l.weights),
                bias: l.bias,
            });
        }
        Model {
            bits: self.bits,
            eigenpairs: self.eigenpairs,
            spline: self.spline,
            wks: None,
            normalization: self.normalization,
            layers,
        }
    }

    /// The version-1 view of `model`, or `None` when it needs version 2.
    fn of(model: &Model<'a>) -> Option<Self> {
        if model.wks.is_some() {
            return None;
        }
        let mut layers = heapless::Vec::new();
        for l in &model.layers {
            let Weights::F32(weights) = l.weights else {
                return None;
            };
            layers
                .push(LayerV1 {
                    inputs: l.inputs,
                    outputs: l.outputs,
                    activation: l.activation,
                    weights,
                    bias: l.bias,
                })
                .ok()?;
        }
        Some(ModelV1 {
            bits: model.bits,
            eigenpairs: model.eigenpairs,
            spline: model.spline,
            normalization: model.normalization,
            layers,
        })
    }
}

fn all_finite(a: &F32Le<'_>) -> bool {
    a.iter().all(f32::is_finite)
}

fn postcard_len<T: Serialize>(value: &T) -> usize {
    // The size flavour cannot fail for these types (no maps, no unknown-length sequences).
    postcard::serialize_with_flavor(value, postcard::ser_flavors::Size::default()).unwrap_or(0)
}

impl<'a> Model<'a> {
    /// Builds and validates a model without a WKS block from its parts (see [`Model::with_wks`]).
    ///
    /// # Errors
    /// As [`Model::with_wks`].
    pub fn new(
        bits: u16,
        eigenpairs: u16,
        spline: SplineTable,
        normalization: Normalization<'a>,
        layers: &[Layer<'a>],
    ) -> Result<Self> {
        Self::with_wks(bits, eigenpairs, spline, None, normalization, layers)
    }

    /// Builds and validates a model from its parts.
    ///
    /// - `bits`: descriptor width `r`, one of [`SUPPORTED_BITS`].
    /// - `eigenpairs`: `s`, the number of eigenpairs per shape the model consumes, 1 ..= [`MAX_EIGENPAIRS`].
    /// - `spline`: `m = spline.bases` in 4 ..= [`MAX_WIDTH`].
    /// - `wks`: the optional WKS block of `E ≥ 1` energies; the input width `m + E` must be
    ///   ≤ [`MAX_WIDTH`].
    /// - `normalization`: none, or a z-score of `m + E` values.
    /// - `layers`: 1 ..= [`MAX_LAYERS`]; the first takes `m + E` inputs, each next one takes
    ///   the previous one's outputs, the last has `bits` outputs; every width ≤ [`MAX_WIDTH`];
    ///   int8 layers have `outputs` finite scales `≥ 0` and values in `−127 ..= 127`.
    ///
    /// # Errors
    /// [`Error::InvalidModel`] naming the first field out of range; [`Error::NonFinite`] when a
    /// weight, scale, bias, normalisation value or spline parameter is NaN or infinite.
    pub fn with_wks(
        bits: u16,
        eigenpairs: u16,
        spline: SplineTable,
        wks: Option<WksBlock>,
        normalization: Normalization<'a>,
        layers: &[Layer<'a>],
    ) -> Result<Self> {
        let layers = heapless::Vec::from_slice(layers)
            .map_err(|_| Error::InvalidModel("more than MAX_LAYERS layers"))?;
        let model = Model {
            bits,
            eigenpairs,
            spline,
            wks,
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
        if let Some(w) = self.wks {
            if w.energies == 0 {
                return Err(Error::InvalidModel("WKS block has no energies"));
            }
        }
        let width = self.input_width();
        if width > MAX_WIDTH {
            return Err(Error::InvalidModel(
                "input width (bases + WKS energies) exceeds MAX_WIDTH",
            ));
        }
        if let Normalization::ZScore { mean, inv_std } = &self.normalization {
            if mean.len() != width || inv_std.len() != width {
                return Err(Error::InvalidModel(
                    "normalisation length differs from the input width",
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
        if usize::from(first.inputs) != width {
            return Err(Error::InvalidModel(
                "first layer inputs differ from the input width",
            ));
        }
        let mut width = width;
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
            match &layer.weights {
                Weights::F32(w) => {
                    if !all_finite(w) {
                        return Err(Error::NonFinite);
                    }
                }
                Weights::Int8 { scales, values } => {
                    if scales.len() != o {
                        return Err(Error::InvalidModel("int8 scale count is not outputs"));
                    }
                    // `scale · 127` finite, so every dequantised weight `scale · q` is (a
                    // finite scale near f32::MAX gave infinite weights; found by fuzzing).
                    if scales.iter().any(|v| !(v * 127.0).is_finite()) {
                        return Err(Error::NonFinite);
                    }
                    if scales.iter().any(|v| v < 0.0) {
                        return Err(Error::InvalidModel("int8 scale is negative"));
                    }
                    if values.iter().any(|q| q == i8::MIN) {
                        return Err(Error::InvalidModel("int8 weight -128 (range is ±127)"));
                    }
                }
            }
            if !all_finite(&layer.bias) {
                return Err(Error::NonFinite);
            }
            width = o;
        }
        if width != usize::from(self.bits) {
            return Err(Error::InvalidModel("last layer outputs differ from bits"));
        }
        Ok(())
    }

    /// Decodes and validates a model file (format version 1 or 2), borrowing the weights from
    /// `bytes` (zero copy). Never panics, whatever the bytes.
    ///
    /// # Errors
    /// [`Error::BadMagic`], [`Error::Truncated`], [`Error::UnsupportedVersion`],
    /// [`Error::ChecksumMismatch`], [`Error::Malformed`] (payload does not decode, or bytes follow
    /// it), and the errors of [`Model::with_wks`] for out-of-range fields.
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
        if !(MIN_FORMAT_VERSION..=FORMAT_VERSION).contains(&version) {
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
        let (model, rest) = if version == 1 {
            let (v1, rest): (ModelV1<'a>, &[u8]) =
                postcard::take_from_bytes(payload).map_err(|_| Error::Malformed)?;
            (v1.into_model(), rest)
        } else {
            postcard::take_from_bytes::<Model<'a>>(payload).map_err(|_| Error::Malformed)?
        };
        if !rest.is_empty() {
            return Err(Error::Malformed);
        }
        model.validate()?;
        Ok(model)
    }

    /// The format version [`Model::write`] emits: 1 when the model has no WKS block and only
    /// `f32` weights, else 2.
    pub fn format_version(&self) -> u16 {
        if ModelV1::of(self).is_some() {
            1
        } else {
            2
        }
    }

    fn payload_len(&self) -> usize {
        match ModelV1::of(self) {
            Some(v1) => postcard_len(&v1),
            None => postcard_len(self),
        }
    }

    /// Size in bytes of the file [`Model::write`] produces.
    pub fn encoded_len(&self) -> usize {
        HEADER_LEN + self.payload_len()
    }

    /// Writes the model file (header + payload, version [`Model::format_version`]) to the start
    /// of `out`; returns the used prefix.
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
        let v1 = ModelV1::of(self);
        let version: u16 = if v1.is_some() { 1 } else { 2 };
        let written = match &v1 {
            Some(v1) => postcard::to_slice(v1, body),
            None => postcard::to_slice(self, body),
        };
        let payload_len = written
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
            version.to_le_bytes(),
            len.to_le_bytes(),
            crc.to_le_bytes(),
        );
        *header = [
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], v[0], v[1], 0, 0, l[0], l[1], l[2],
            l[3], c[0], c[1], c[2], c[3],
        ];
        Ok(file)
    }

    /// Bytes of scratch [`Model::quantized`] needs: per `f32` layer, `4 · outputs` for the row
    /// scales and `outputs · inputs` for the values (0 for a model already all int8).
    pub fn quantized_scratch_len(&self) -> usize {
        self.layers
            .iter()
            .filter(|l| !l.weights.is_int8())
            .map(|l| l.weights.len() + 4 * usize::from(l.outputs))
            .sum()
    }

    /// The same model with every `f32` layer quantised to int8 ([`Weights::Int8`], each row by
    /// [`quantize_row`]); biases, spline, WKS block and normalisation unchanged, int8 layers kept.
    /// The new weights live in `scratch` (at least [`Model::quantized_scratch_len`] bytes), the
    /// rest is borrowed from `self`. This is the one quantiser: `lbssd quantize` and the firmware
    /// both use it, so a model quantised anywhere has the same bytes.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `scratch` is too short.
    pub fn quantized<'b>(&self, scratch: &'b mut [u8]) -> Result<Model<'b>>
    where
        'a: 'b,
    {
        let capacity = scratch.len();
        let needed = self.quantized_scratch_len();
        if capacity < needed {
            return Err(Error::CapacityExceeded { capacity, needed });
        }
        let mut layers: heapless::Vec<Layer<'b>, MAX_LAYERS> = heapless::Vec::new();
        let mut rest = scratch;
        for l in &self.layers {
            let weights = match l.weights {
                Weights::Int8 { .. } => l.weights,
                Weights::F32(w) => {
                    let (i, o) = (usize::from(l.inputs), usize::from(l.outputs));
                    let short = Error::CapacityExceeded { capacity, needed };
                    let (scales, tail) = core::mem::take(&mut rest)
                        .split_at_mut_checked(4 * o)
                        .ok_or(short)?;
                    let (values, tail) = tail.split_at_mut_checked(w.len()).ok_or(short)?;
                    rest = tail;
                    let mut row = [0.0f32; MAX_WIDTH];
                    let (words, _) = w.bytes().as_chunks::<4>();
                    for ((ws, out), scale) in words
                        .chunks(i.max(1))
                        .zip(values.chunks_mut(i.max(1)))
                        .zip(scales.as_chunks_mut::<4>().0)
                    {
                        let row = row.get_mut(..ws.len()).ok_or(Error::Malformed)?;
                        for (r, b) in row.iter_mut().zip(ws) {
                            *r = f32::from_le_bytes(*b);
                        }
                        *scale = quantize_row(row, out)?.to_le_bytes();
                    }
                    Weights::Int8 {
                        scales: F32Le(scales),
                        values: I8s(values),
                    }
                }
            };
            layers
                .push(Layer { weights, ..*l })
                .map_err(|_| Error::InvalidModel("more than MAX_LAYERS layers"))?;
        }
        let model = Model {
            bits: self.bits,
            eigenpairs: self.eigenpairs,
            spline: self.spline,
            wks: self.wks,
            normalization: self.normalization,
            layers,
        };
        model.validate()?;
        Ok(model)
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
    /// The WKS input block, if the model has one.
    pub fn wks(&self) -> Option<WksBlock> {
        self.wks
    }
    /// Number of WKS energies `E` (0 without a WKS block).
    pub fn wks_energies(&self) -> usize {
        self.wks.map_or(0, |w| usize::from(w.energies))
    }
    /// Width of the input vector, `m + E`: the first layer's input count.
    pub fn input_width(&self) -> usize {
        usize::from(self.spline.bases) + self.wks_energies()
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
    /// `lbssd model v1: 64 bits, 300 eigenpairs, 150 bases (origin -72.3, spacing 24.1), z-score, 150-100-80-64 tanh/tanh/tanh`
    /// or, with a WKS block and int8 weights,
    /// `lbssd model v2: 64 bits, 300 eigenpairs, 150 bases (origin -72.3, spacing 24.1), WKS 100 energies, z-score, 250-100-80-64 tanh/tanh/tanh, int8 weights`.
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
            "lbssd model v{}: {} bits, {} eigenpairs, {} bases (origin {}, spacing {}), ",
            m.format_version(),
            m.bits,
            m.eigenpairs,
            m.spline.bases,
            m.spline.origin,
            m.spline.spacing,
        )?;
        if let Some(w) = m.wks {
            write!(f, "WKS {} energies, ", w.energies)?;
        }
        f.write_str(match m.normalization {
            Normalization::None => "no normalisation, ",
            Normalization::ZScore { .. } => "z-score, ",
        })?;
        write!(f, "{}", m.input_width())?;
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
        let int8 = m.layers.iter().filter(|l| l.weights.is_int8()).count();
        if int8 == m.layers.len() {
            f.write_str(", int8 weights")?;
        } else if int8 > 0 {
            write!(f, ", int8 weights in {int8} of {} layers", m.layers.len())?;
        }
        Ok(())
    }
}

/// Quantises one weight row for [`Weights::Int8`]: returns `scale = max_i |w_i| / 127` (0 for an
/// all-zero row) and writes `q_i = round(w_i / scale)` (nearest, halves away from zero, so
/// `|q_i| ≤ 127`) as two's-complement bytes to the start of `out`.
///
/// # Errors
/// [`Error::NonFinite`] for a NaN or infinite weight; [`Error::CapacityExceeded`] when
/// `out.len() < row.len()`.
pub fn quantize_row(row: &[f32], out: &mut [u8]) -> Result<f32> {
    let capacity = out.len();
    let out = out.get_mut(..row.len()).ok_or(Error::CapacityExceeded {
        capacity,
        needed: row.len(),
    })?;
    if !row.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite);
    }
    let amax = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    if amax == 0.0 {
        out.fill(0);
        return Ok(0.0);
    }
    let scale = amax / 127.0;
    for (q, &w) in out.iter_mut().zip(row) {
        let v = libm::roundf(w / scale).clamp(-127.0, 127.0);
        *q = (v as i8).to_le_bytes()[0];
    }
    Ok(scale)
}
