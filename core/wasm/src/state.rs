//! The module's state and every operation behind the exports, in safe Rust.
//!
//! JS never hands Rust an arbitrary pointer to dereference: it asks [`State::alloc`] for a
//! buffer, writes into the module's memory at the returned address, and then names the buffer by
//! that address. Every address is looked up in the buffer table, and every length checked against
//! the buffer's size, before any byte is read or written. Buffers are `Vec<u64>`, so each starts
//! 8-byte aligned and can be viewed as `f32`, `u32` or any descriptor type without copying.
//!
//! # Byte layouts (all little-endian: wasm32 is little-endian)
//! - eigenvalues: `s` × `f32`; rows: `n·s` × `f32`, row-major (vertex `v`'s row is
//!   `[v·s, (v+1)·s)`), entries of M-orthonormal eigenvectors on the unit-area shape;
//! - descriptors: `n` codes of `r/8` bytes each, in the core's serialised bit order (byte `k`,
//!   bit `j` is output unit `8k + j`, see `lbssd_core::code`);
//! - match results: `u32` indices and `u32` Hamming distances, one array each.

use crate::error::{code, ExportError, Result};
use alloc::{string::String, vec, vec::Vec};
use bytemuck::Pod;
use lbssd_core::{nearest_all, top_k, Code, Match, Model, ShapeBasis, SplineTap};

#[cfg(not(target_endian = "little"))]
compile_error!("descriptor buffers are viewed in place as little-endian codes");

/// Largest `k` of [`State::top_k`]. One `top_k::<C, MAX_TOP_K>` instantiation per width serves
/// every smaller `k` (see `top_k_typed`), which keeps the module small.
pub const MAX_TOP_K: usize = 16;

/// An object a handle refers to.
#[derive(Debug)]
enum Object {
    /// A validated model file: its bytes (in 8-byte words) and byte length.
    Model { words: Vec<u64>, len: usize },
    /// A shape's spectrum: `s` eigenvalues and `vertices · s` row values.
    Spectrum {
        eigenvalues: Vec<f32>,
        rows: Vec<u64>,
        vertices: usize,
    },
}

/// Everything the module holds: JS-visible buffers, objects by handle, and the last error.
///
/// The tables are plain vectors searched linearly: a page holds a handful of buffers and objects,
/// and a map type would cost more code size than it saves time.
#[derive(Debug, Default)]
pub struct State {
    buffers: Vec<(usize, Vec<u64>)>,
    objects: Vec<(i32, Object)>,
    next_handle: i32,
    /// Code of the last failed call, [`code::OK`] after a success.
    pub error_code: i32,
    /// Message of the last failed call (empty after a success).
    pub error_message: String,
}

fn words_for(bytes: usize) -> usize {
    bytes.div_ceil(8).max(1)
}

fn as_bytes(words: &[u64]) -> &[u8] {
    bytemuck::cast_slice(words)
}

/// The first `bytes` bytes of `words`, or a [`code::BAD_BUFFER`] error naming `what`.
/// Not generic and never inlined: the error formatting exists once, not once per code width.
#[inline(never)]
fn prefix<'w>(words: &'w [u64], bytes: Option<usize>, what: &str) -> Result<&'w [u8]> {
    let have = words.len() * 8;
    bytes
        .and_then(|n| as_bytes(words).get(..n))
        .ok_or_else(|| too_short(bytes, have, what))
}

/// Mutable form of [`prefix`].
#[inline(never)]
fn prefix_mut<'w>(words: &'w mut [u64], bytes: Option<usize>, what: &str) -> Result<&'w mut [u8]> {
    let have = words.len() * 8;
    let all: &mut [u8] = bytemuck::cast_slice_mut(words);
    bytes
        .and_then(|n| all.get_mut(..n))
        .ok_or_else(|| too_short(bytes, have, what))
}

#[inline(never)]
fn too_short(bytes: Option<usize>, have: usize, what: &str) -> ExportError {
    match bytes {
        Some(n) => ExportError::bad_buffer(msg![
            what,
            ": ",
            n,
            " bytes needed, the buffer holds ",
            have
        ]),
        None => ExportError::bad_buffer(msg![what, ": length overflows"]),
    }
}

#[inline(never)]
fn no_buffer(what: &str, addr: usize) -> ExportError {
    ExportError::bad_buffer(msg![
        what,
        ": no live buffer from lbssd_alloc at address ",
        addr
    ])
}

fn cast_error(_: bytemuck::PodCastError) -> ExportError {
    // Cannot happen: buffers are 8-byte aligned and `prefix` cut an exact multiple of the size.
    ExportError::bad_buffer("buffer cannot be viewed as the requested type")
}

/// The first `count` values of type `T` in `words`, or a [`code::BAD_BUFFER`] error naming `what`.
fn view<'w, T: Pod>(words: &'w [u64], count: usize, what: &str) -> Result<&'w [T]> {
    let bytes = prefix(words, count.checked_mul(size_of::<T>()), what)?;
    bytemuck::try_cast_slice(bytes).map_err(cast_error)
}

/// Mutable form of [`view`].
fn view_mut<'w, T: Pod>(words: &'w mut [u64], count: usize, what: &str) -> Result<&'w mut [T]> {
    let bytes = prefix_mut(words, count.checked_mul(size_of::<T>()), what)?;
    bytemuck::try_cast_slice_mut(bytes).map_err(cast_error)
}

/// Index of the first non-finite value, if any.
fn first_non_finite(values: &[f32]) -> Option<usize> {
    values.iter().position(|v| !v.is_finite())
}

/// Names a non-finite value without the float formatter (which alone would add ~17 KiB).
fn describe(v: Option<&f32>) -> &'static str {
    match v {
        Some(x) if x.is_nan() => "NaN",
        Some(x) if *x > 0.0 => "+infinity",
        Some(_) => "-infinity",
        None => "missing",
    }
}

/// Calls `$f::<C>($args)` with `C` the descriptor type of `$bits` bits.
macro_rules! with_code_type {
    ($bits:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $bits {
            16 => $f::<u16>($($arg),*),
            32 => $f::<u32>($($arg),*),
            64 => $f::<u64>($($arg),*),
            128 => $f::<[u64; 2]>($($arg),*),
            192 => $f::<[u64; 3]>($($arg),*),
            256 => $f::<[u64; 4]>($($arg),*),
            other => Err(ExportError::bad_argument($crate::msg![
                "descriptor width ", other, " bits is not one of 16, 32, 64, 128, 192, 256"
            ])),
        }
    };
}

#[inline(never)]
fn encode_typed<C: Code + Pod>(
    model: &Model<'_>,
    basis: ShapeBasis<'_>,
    rows: &[f32],
    out: &mut [u64],
    vertices: usize,
) -> Result<()> {
    let codes: &mut [C] = view_mut(out, vertices, "descriptor output")?;
    model
        .encode_rows(basis, rows, codes)
        .map_err(|e| ExportError::core("encoding the spectrum's rows", e))
}

#[inline(never)]
fn match_typed<C: Code + Pod>(
    queries: (&[u64], usize),
    db: (&[u64], usize),
    index: &mut [u64],
    distance: &mut [u64],
) -> Result<()> {
    let q: &[C] = view(queries.0, queries.1, "queries")?;
    let d: &[C] = view(db.0, db.1, "database")?;
    let index: &mut [u32] = view_mut(index, q.len(), "index output")?;
    let distance: &mut [u32] = view_mut(distance, q.len(), "distance output")?;
    let mut found = vec![Match::default(); q.len()];
    nearest_all(q, d, &mut found).map_err(|e| ExportError::core("matching", e))?;
    for ((m, i), dist) in found.iter().zip(index.iter_mut()).zip(distance.iter_mut()) {
        *i = m.index;
        *dist = m.distance;
    }
    Ok(())
}

fn top_k_fixed<C: Code, const K: usize>(
    q: &[C],
    db: &[C],
    k: usize,
    index: &mut [u32],
    distance: &mut [u32],
) -> Result<()> {
    // `top_k::<K>` returns the K best in (distance, index) order, a total order, so its first k
    // entries are exactly the k best: one instantiation per power of two serves every k below it.
    for ((query, idx), dist) in q
        .iter()
        .zip(index.chunks_exact_mut(k))
        .zip(distance.chunks_exact_mut(k))
    {
        let top = top_k::<C, K>(query, db).map_err(|e| ExportError::core("top-k matching", e))?;
        for ((m, i), d) in top.iter().zip(idx.iter_mut()).zip(dist.iter_mut()) {
            *i = m.index;
            *d = m.distance;
        }
    }
    Ok(())
}

#[inline(never)]
fn top_k_typed<C: Code + Pod>(
    k: usize,
    queries: (&[u64], usize),
    db: (&[u64], usize),
    index: &mut [u64],
    distance: &mut [u64],
) -> Result<usize> {
    let q: &[C] = view(queries.0, queries.1, "queries")?;
    let d: &[C] = view(db.0, db.1, "database")?;
    if d.is_empty() {
        return Err(ExportError::core(
            "top-k matching",
            lbssd_core::Error::Empty,
        ));
    }
    let k = k.min(d.len());
    let total = q
        .len()
        .checked_mul(k)
        .ok_or_else(|| ExportError::bad_argument("queries × k overflows"))?;
    let index: &mut [u32] = view_mut(index, total, "index output")?;
    let distance: &mut [u32] = view_mut(distance, total, "distance output")?;
    top_k_fixed::<C, MAX_TOP_K>(q, d, k, index, distance)?;
    Ok(k)
}

impl State {
    /// An empty state (no buffers, no objects), usable in a `static`.
    pub const fn new() -> Self {
        Self {
            buffers: Vec::new(),
            objects: Vec::new(),
            next_handle: 0,
            error_code: code::OK,
            error_message: String::new(),
        }
    }

    /// A new zero-filled buffer of at least `bytes` bytes (rounded up to 8); returns its address.
    ///
    /// # Errors
    /// [`code::OUT_OF_MEMORY`] when the memory cannot grow.
    pub fn alloc(&mut self, bytes: usize) -> Result<usize> {
        let words = words_for(bytes);
        let mut v: Vec<u64> = Vec::new();
        v.try_reserve_exact(words).map_err(|_| {
            ExportError::new(
                code::OUT_OF_MEMORY,
                msg!["cannot allocate ", bytes, " bytes in the WASM memory"],
            )
        })?;
        v.resize(words, 0);
        let addr = v.as_ptr() as usize;
        self.buffers.push((addr, v));
        Ok(addr)
    }

    /// Frees the buffer at `addr`.
    ///
    /// # Errors
    /// [`code::BAD_BUFFER`] when no live buffer starts at `addr`.
    pub fn free(&mut self, addr: usize) -> Result<()> {
        self.take(addr, "free").map(drop)
    }

    /// Number of live buffers (for leak checks in tests).
    pub fn live_buffers(&self) -> usize {
        self.buffers.len()
    }

    /// Number of live objects (models and spectra).
    pub fn live_objects(&self) -> usize {
        self.objects.len()
    }

    fn buffer(&self, addr: usize, what: &str) -> Result<&Vec<u64>> {
        self.buffers
            .iter()
            .find(|(a, _)| *a == addr)
            .map(|(_, v)| v)
            .ok_or_else(|| no_buffer(what, addr))
    }

    /// Takes an output buffer out of the table while it is written (reinsert with `put_back`).
    fn take(&mut self, addr: usize, what: &str) -> Result<Vec<u64>> {
        let pos = self.buffers.iter().position(|(a, _)| *a == addr);
        pos.map(|p| self.buffers.swap_remove(p).1)
            .ok_or_else(|| no_buffer(what, addr))
    }

    fn put_back(&mut self, addr: usize, v: Vec<u64>) {
        self.buffers.push((addr, v));
    }

    fn object(&self, handle: i32) -> Option<&Object> {
        self.objects
            .iter()
            .find(|(h, _)| *h == handle)
            .map(|(_, o)| o)
    }

    fn insert(&mut self, object: Object) -> Result<i32> {
        let handle = self
            .next_handle
            .checked_add(1)
            .ok_or_else(|| ExportError::new(code::OUT_OF_MEMORY, "handles exhausted"))?;
        self.next_handle = handle;
        self.objects.push((handle, object));
        Ok(handle)
    }

    /// The model with `handle`, decoded in place from its stored bytes.
    fn model(&self, handle: i32) -> Result<Model<'_>> {
        match self.object(handle) {
            Some(Object::Model { words, len }) => {
                let bytes = as_bytes(words)
                    .get(..*len)
                    .ok_or_else(|| ExportError::bad_handle("model", handle))?;
                Model::from_bytes(bytes).map_err(|e| ExportError::core("model", e))
            }
            _ => Err(ExportError::bad_handle("model", handle)),
        }
    }

    /// Validates the model file in the first `len` bytes of buffer `addr` and keeps a copy;
    /// returns its handle (≥ 1). The buffer stays the caller's.
    ///
    /// # Errors
    /// [`code::BAD_BUFFER`], and every model-file error of `Model::from_bytes` (bad magic,
    /// truncated, unsupported version, checksum mismatch, malformed, invalid model, non-finite).
    pub fn model_load(&mut self, addr: usize, len: usize) -> Result<i32> {
        let src: &[u8] = view(self.buffer(addr, "model bytes")?, len, "model bytes")?;
        Model::from_bytes(src).map_err(|e| ExportError::core("loading the model", e))?;
        let mut words = vec![0u64; words_for(len)];
        view_mut::<u8>(&mut words, len, "model copy")?.copy_from_slice(src);
        self.insert(Object::Model { words, len })
    }

    /// `(bits r, eigenpairs s, spline bases m, layer count)` of a model.
    ///
    /// # Errors
    /// [`code::BAD_HANDLE`].
    pub fn model_dims(&self, handle: i32) -> Result<[usize; 4]> {
        let m = self.model(handle)?;
        Ok([
            m.bits(),
            m.eigenpairs(),
            usize::from(m.spline().bases),
            m.layers().len(),
        ])
    }

    /// Output width of layer `layer` (0 = first) of a model.
    ///
    /// # Errors
    /// [`code::BAD_HANDLE`]; [`code::BAD_ARGUMENT`] for a layer index past the last.
    pub fn model_layer_outputs(&self, handle: i32, layer: usize) -> Result<usize> {
        let m = self.model(handle)?;
        m.layers()
            .get(layer)
            .map(|l| usize::from(l.outputs))
            .ok_or_else(|| ExportError::bad_argument(msg!["model has no layer ", layer]))
    }

    /// Loads a spectrum: `eig_count` eigenvalues (`f32`) from buffer `eig_addr` and
    /// `rows_count = vertices · eig_count` row values (`f32`, row-major) from buffer `rows_addr`,
    /// both copied. Returns its handle (≥ 1).
    ///
    /// # Errors
    /// [`code::BAD_BUFFER`]; [`code::EMPTY`] for no eigenvalues or no rows;
    /// [`code::DIMENSION_MISMATCH`] when `rows_count` is not a multiple of `eig_count`;
    /// [`code::NON_FINITE`] naming the first NaN or infinite value.
    pub fn spectrum_load(
        &mut self,
        eig_addr: usize,
        eig_count: usize,
        rows_addr: usize,
        rows_count: usize,
    ) -> Result<i32> {
        if eig_count == 0 || rows_count == 0 {
            return Err(ExportError::new(
                code::EMPTY,
                msg![
                    "spectrum has ",
                    eig_count,
                    " eigenvalues and ",
                    rows_count,
                    " row values; both must be non-zero"
                ],
            ));
        }
        if !rows_count.is_multiple_of(eig_count) {
            return Err(ExportError::dimension(msg![
                "spectrum rows hold ",
                rows_count,
                " values, not a multiple of the ",
                eig_count,
                " eigenvalues (rows are vertices × eigenpairs, row-major)"
            ]));
        }
        let eig: &[f32] = view(
            self.buffer(eig_addr, "eigenvalues")?,
            eig_count,
            "eigenvalues",
        )?;
        if let Some(i) = first_non_finite(eig) {
            return Err(ExportError::new(
                code::NON_FINITE,
                msg![
                    "eigenvalue ",
                    i,
                    " is ",
                    describe(eig.get(i)),
                    " (must be finite)"
                ],
            ));
        }
        let rows: &[f32] = view(self.buffer(rows_addr, "rows")?, rows_count, "rows")?;
        if let Some(i) = first_non_finite(rows) {
            return Err(ExportError::new(
                code::NON_FINITE,
                msg![
                    "row value ",
                    i,
                    " (vertex ",
                    i / eig_count,
                    ", eigenpair ",
                    i % eig_count,
                    ") is ",
                    describe(rows.get(i)),
                    " (must be finite)"
                ],
            ));
        }
        let eigenvalues = eig.to_vec();
        let mut copy = vec![0u64; words_for(rows_count * 4)];
        view_mut::<f32>(&mut copy, rows_count, "rows copy")?.copy_from_slice(rows);
        self.insert(Object::Spectrum {
            eigenvalues,
            rows: copy,
            vertices: rows_count / eig_count,
        })
    }

    /// `(vertices n, eigenpairs s)` of a spectrum.
    ///
    /// # Errors
    /// [`code::BAD_HANDLE`].
    pub fn spectrum_dims(&self, handle: i32) -> Result<[usize; 2]> {
        match self.object(handle) {
            Some(Object::Spectrum {
                eigenvalues,
                vertices,
                ..
            }) => Ok([*vertices, eigenvalues.len()]),
            _ => Err(ExportError::bad_handle("spectrum", handle)),
        }
    }

    /// Encodes every vertex of spectrum `spectrum` with model `model`: `n` descriptors of
    /// `r/8` bytes into buffer `out_addr`, which must hold at least `n · r/8` bytes. Returns `n`.
    ///
    /// # Errors
    /// [`code::BAD_HANDLE`]; [`code::DIMENSION_MISMATCH`] when the spectrum's eigenpair count is
    /// not the model's `s`; [`code::BAD_BUFFER`] for a missing or short output; the core's
    /// encoding errors.
    pub fn encode(&mut self, model: i32, spectrum: i32, out_addr: usize) -> Result<usize> {
        let mut out = self.take(out_addr, "descriptor output")?;
        let result = self.encode_into(model, spectrum, &mut out);
        self.put_back(out_addr, out);
        result
    }

    fn encode_into(&self, model: i32, spectrum: i32, out: &mut [u64]) -> Result<usize> {
        let m = self.model(model)?;
        let Some(Object::Spectrum {
            eigenvalues,
            rows,
            vertices,
        }) = self.object(spectrum)
        else {
            return Err(ExportError::bad_handle("spectrum", spectrum));
        };
        if eigenvalues.len() != m.eigenpairs() {
            return Err(ExportError::dimension(msg![
                "the spectrum has ",
                eigenvalues.len(),
                " eigenpairs but the model consumes exactly ",
                m.eigenpairs()
            ]));
        }
        // The per-shape basis: spline taps and, for a model with a WKS input block (format v2),
        // its E × s weights (4·E·s bytes of heap, e.g. 120 kB for E = 100, s = 300).
        let mut taps = vec![SplineTap::default(); eigenvalues.len()];
        let mut wks = vec![0.0f32; m.wks_weights_len()];
        let basis = m
            .shape_basis(eigenvalues, &mut taps, &mut wks)
            .map_err(|e| ExportError::core("spline taps and WKS weights of the eigenvalues", e))?;
        let rows: &[f32] = view(rows, vertices * eigenvalues.len(), "rows")?;
        with_code_type!(m.bits(), encode_typed(&m, basis, rows, out, *vertices))?;
        Ok(*vertices)
    }

    /// Top-1 matching: for each of `q_count` queries (`bits`-bit descriptors in buffer `q_addr`)
    /// the nearest of `db_count` database descriptors (buffer `db_addr`; lowest index among
    /// equal distances). Writes `q_count` `u32` indices to `index_addr` and `u32` distances to
    /// `distance_addr`.
    ///
    /// # Errors
    /// [`code::BAD_ARGUMENT`] for an unsupported width or aliased outputs; [`code::BAD_BUFFER`];
    /// [`code::EMPTY`] for an empty database.
    pub fn nearest(
        &mut self,
        bits: usize,
        (q_addr, q_count): (usize, usize),
        (db_addr, db_count): (usize, usize),
        index_addr: usize,
        distance_addr: usize,
    ) -> Result<()> {
        self.with_outputs(index_addr, distance_addr, |s, index, distance| {
            let q = (s.buffer(q_addr, "queries")?.as_slice(), q_count);
            let db = (s.buffer(db_addr, "database")?.as_slice(), db_count);
            with_code_type!(bits, match_typed(q, db, index, distance))
        })
    }

    /// Top-k matching: for each query the `min(k, db_count)` nearest database descriptors, best
    /// first (by distance, then lowest index), `k'` per query, row-major (`q_count × k'` `u32`
    /// indices and distances). `1 ≤ k ≤` [`MAX_TOP_K`]. Returns `k'`.
    ///
    /// # Errors
    /// As [`State::nearest`]; [`code::BAD_ARGUMENT`] for `k` out of range.
    pub fn top_k(
        &mut self,
        bits: usize,
        k: usize,
        (q_addr, q_count): (usize, usize),
        (db_addr, db_count): (usize, usize),
        index_addr: usize,
        distance_addr: usize,
    ) -> Result<usize> {
        if !(1..=MAX_TOP_K).contains(&k) {
            return Err(ExportError::bad_argument(msg![
                "k = ",
                k,
                " is out of 1..=",
                MAX_TOP_K
            ]));
        }
        self.with_outputs(index_addr, distance_addr, |s, index, distance| {
            let q = (s.buffer(q_addr, "queries")?.as_slice(), q_count);
            let db = (s.buffer(db_addr, "database")?.as_slice(), db_count);
            with_code_type!(bits, top_k_typed(k, q, db, index, distance))
        })
    }

    /// Runs `f` with two distinct output buffers taken out of the table, then puts them back.
    fn with_outputs<R>(
        &mut self,
        index_addr: usize,
        distance_addr: usize,
        f: impl FnOnce(&Self, &mut [u64], &mut [u64]) -> Result<R>,
    ) -> Result<R> {
        if index_addr == distance_addr {
            return Err(ExportError::bad_argument(
                "the index and distance outputs must be different buffers",
            ));
        }
        let mut index = self.take(index_addr, "index output")?;
        let mut distance = match self.take(distance_addr, "distance output") {
            Ok(d) => d,
            Err(e) => {
                self.put_back(index_addr, index);
                return Err(e);
            }
        };
        let result = f(self, &mut index, &mut distance);
        self.put_back(index_addr, index);
        self.put_back(distance_addr, distance);
        result
    }

    /// Releases a model or spectrum.
    ///
    /// # Errors
    /// [`code::BAD_HANDLE`] when `handle` is not live.
    pub fn release(&mut self, handle: i32) -> Result<()> {
        let pos = self.objects.iter().position(|(h, _)| *h == handle);
        pos.map(|p| drop(self.objects.swap_remove(p)))
            .ok_or_else(|| ExportError::bad_handle("model or spectrum", handle))
    }

    /// CRC-32 (ISO-HDLC, the zlib CRC) of the first `len` bytes of buffer `addr`.
    ///
    /// # Errors
    /// [`code::BAD_BUFFER`].
    pub fn crc32(&self, addr: usize, len: usize) -> Result<u32> {
        let bytes: &[u8] = view(self.buffer(addr, "crc input")?, len, "crc input")?;
        Ok(lbssd_core::crc32(bytes))
    }

    /// Records the outcome of a call: clears the error on success, stores code and message on
    /// failure; returns `on_ok(value)` or `-1`.
    pub fn finish<T>(&mut self, r: Result<T>, on_ok: impl FnOnce(T) -> i32) -> i32 {
        match r {
            Ok(v) => {
                self.error_code = code::OK;
                self.error_message.clear();
                on_ok(v)
            }
            Err(e) => {
                self.error_code = e.code;
                self.error_message = e.message;
                -1
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_f32(s: &mut State, values: &[f32]) -> usize {
        let addr = s.alloc(values.len() * 4).unwrap();
        let (_, buf) = s.buffers.iter_mut().find(|(a, _)| *a == addr).unwrap();
        view_mut::<f32>(buf, values.len(), "test")
            .unwrap()
            .copy_from_slice(values);
        addr
    }

    #[test]
    fn buffers_are_found_only_by_their_start_and_freed_once() {
        let mut s = State::new();
        let a = s.alloc(10).unwrap();
        assert_eq!(s.live_buffers(), 1);
        assert_eq!(s.crc32(a, 16).unwrap(), lbssd_core::crc32(&[0; 16]));
        assert_eq!(s.crc32(a, 17).unwrap_err().code, code::BAD_BUFFER);
        assert_eq!(s.crc32(a + 8, 1).unwrap_err().code, code::BAD_BUFFER);
        s.free(a).unwrap();
        assert_eq!(s.free(a).unwrap_err().code, code::BAD_BUFFER);
        assert_eq!(s.live_buffers(), 0);
    }

    #[test]
    fn spectrum_errors_name_the_bad_value() {
        let mut s = State::new();
        let eig = write_f32(&mut s, &[0.0, 1.0, 2.0]);
        let rows = write_f32(&mut s, &[1.0, 2.0, 3.0, 4.0, f32::INFINITY, 6.0]);
        let e = s.spectrum_load(eig, 3, rows, 6).unwrap_err();
        assert_eq!(e.code, code::NON_FINITE);
        assert_eq!(
            e.message,
            "row value 4 (vertex 1, eigenpair 1) is +infinity (must be finite)"
        );
        assert_eq!(
            s.spectrum_load(eig, 3, rows, 5).unwrap_err().code,
            code::DIMENSION_MISMATCH
        );
        let h = s.spectrum_load(eig, 3, rows, 3).unwrap();
        assert_eq!(s.spectrum_dims(h).unwrap(), [1, 3]);
        s.release(h).unwrap();
        assert_eq!(s.release(h).unwrap_err().code, code::BAD_HANDLE);
    }

    #[test]
    fn finish_records_and_clears_errors() {
        let mut s = State::new();
        let r: Result<()> = Err(ExportError::bad_argument("nope"));
        assert_eq!(s.finish(r, |()| 0), -1);
        assert_eq!(
            (s.error_code, s.error_message.as_str()),
            (code::BAD_ARGUMENT, "nope")
        );
        assert_eq!(s.finish(Ok(7), |v| v), 7);
        assert_eq!((s.error_code, s.error_message.as_str()), (code::OK, ""));
    }

    #[test]
    fn unsupported_widths_and_k_are_rejected() {
        let mut s = State::new();
        let q = s.alloc(64).unwrap();
        let (i, d) = (s.alloc(64).unwrap(), s.alloc(64).unwrap());
        let e = s.nearest(48, (q, 1), (q, 1), i, d).unwrap_err();
        assert_eq!(e.code, code::BAD_ARGUMENT);
        assert!(e.message.contains("48 bits"), "{}", e.message);
        assert_eq!(
            s.top_k(64, MAX_TOP_K + 1, (q, 1), (q, 1), i, d)
                .unwrap_err()
                .code,
            code::BAD_ARGUMENT
        );
        assert_eq!(s.top_k(64, 3, (q, 2), (q, 2), i, d).unwrap(), 2);
        // Outputs went back into the table after the calls.
        assert_eq!(s.live_buffers(), 3);
    }
}
