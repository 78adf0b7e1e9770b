//! NumPy files: `.npy` (one dense matrix, `lbssd geodesics`) and uncompressed `.npz` archives of
//! a mesh's operators and spectrum (`lbssd spectrum --npz`), written atomically
//! ([`super::atomic`]). Errors are [`SpectrumFileError`]'s `Io` and `Invalid` variants.

use super::atomic::{write_bytes_atomic, Transaction};
use faer::Mat;
use lbssd_geometry::spectrum::{SpectrumFileError, SpectrumRecord};
use sprs::CsMat;
use std::path::Path;

/// The zip entries' CRC-32, slice-by-16 (the same checksum as the bytewise table, faster on
/// large arrays).
const CRC32: crc::Crc<u32, crc::Table<16>> =
    crc::Crc::<u32, crc::Table<16>>::new(&crc::CRC_32_ISO_HDLC);

/// One `.npy` array: `descr` is the NumPy dtype string (`<f8`, `<i8`, `<u8`), `shape` its shape,
/// `fortran` true for column-major data.
fn npy(descr: &str, shape: &[usize], fortran: bool, data: &[u8]) -> Vec<u8> {
    let shape_txt = match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape_txt}, }}",
        if fortran { "True" } else { "False" }
    );
    // Magic (6) + version (2) + length (2) + header, padded with spaces to a multiple of 64,
    // ending in '\n' (NumPy format 1.0).
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// Writes a dense matrix as a NumPy `.npy` file (`<f8`, Fortran order, shape `(rows, cols)`),
/// atomically.
///
/// # Errors
/// [`SpectrumFileError::Io`].
pub fn write_npy(path: &Path, m: &Mat<f64>) -> Result<(), SpectrumFileError> {
    let (r, c) = (m.nrows(), m.ncols());
    let data = le_f64((0..c).flat_map(|j| (0..r).map(move |i| m[(i, j)])));
    write_atomically(path, &npy("<f8", &[r, c], true, &data))
}

/// [`write_npy`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// The I/O error of writing the temporary file.
pub fn stage_npy(
    tx: &mut super::atomic::Transaction,
    path: &Path,
    m: &Mat<f64>,
) -> std::io::Result<()> {
    let (r, c) = (m.nrows(), m.ncols());
    let data = le_f64((0..c).flat_map(|j| (0..r).map(move |i| m[(i, j)])));
    tx.write_bytes(path, &npy("<f8", &[r, c], true, &data))
}

fn le_f64(xs: impl IntoIterator<Item = f64>) -> Vec<u8> {
    xs.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn le_i64(xs: impl IntoIterator<Item = usize>) -> Vec<u8> {
    xs.into_iter()
        .flat_map(|x| (x as i64).to_le_bytes())
        .collect()
}

/// A stored (uncompressed) zip archive of named members (no zip64: each member and the whole
/// archive must stay below 4 GiB).
fn zip_stored(members: &[(String, Vec<u8>)]) -> Result<Vec<u8>, SpectrumFileError> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    // 1980-01-01 00:00 in DOS format: fixed so identical inputs give identical files.
    let (dos_time, dos_date) = (0u16, (1u16 << 5) | 1);
    for (name, data) in members {
        let size = u32::try_from(data.len())
            .map_err(|_| SpectrumFileError::Invalid("npz member larger than 4 GiB"))?;
        let offset = u32::try_from(out.len())
            .map_err(|_| SpectrumFileError::Invalid("npz archive larger than 4 GiB"))?;
        let crc = CRC32.checksum(data);
        let mut common = Vec::new();
        common.extend_from_slice(&20u16.to_le_bytes()); // version needed
        common.extend_from_slice(&0u16.to_le_bytes()); // flags
        common.extend_from_slice(&0u16.to_le_bytes()); // method: stored
        common.extend_from_slice(&dos_time.to_le_bytes());
        common.extend_from_slice(&dos_date.to_le_bytes());
        common.extend_from_slice(&crc.to_le_bytes());
        common.extend_from_slice(&size.to_le_bytes());
        common.extend_from_slice(&size.to_le_bytes());
        common.extend_from_slice(&(name.len() as u16).to_le_bytes());
        common.extend_from_slice(&0u16.to_le_bytes()); // extra length
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        out.extend_from_slice(&common);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // version made by
        central.extend_from_slice(&common);
        central.extend_from_slice(&0u16.to_le_bytes()); // comment length
        central.extend_from_slice(&0u16.to_le_bytes()); // disk number
        central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let cd_offset = u32::try_from(out.len())
        .map_err(|_| SpectrumFileError::Invalid("npz archive larger than 4 GiB"))?;
    let cd_len = central.len() as u32;
    out.extend_from_slice(&central);
    let count = members.len() as u16;
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&cd_len.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    Ok(out)
}

/// Writes an uncompressed `.npz` (a zip of `.npy` files, readable by `numpy.load`) holding:
///
/// - `L_data` (`<f8`), `L_indices`, `L_indptr` (`<i8`), `L_shape` (`<i8`, `(2,)`): the stiffness
///   in CSC form, so `scipy.sparse.csc_matrix((z["L_data"], z["L_indices"], z["L_indptr"]),
///   shape=tuple(z["L_shape"]))` rebuilds it;
/// - `M_diag` (`<f8`, `(n,)`): the lumped mass diagonal (`M = scipy.sparse.diags(z["M_diag"])`);
/// - `eigenvalues` (`<f8`, `(k,)`) and `eigenvectors` (`<f8`, `(n, k)`, Fortran order), when a
///   record is given; `residuals` (`<f8`, `(k,)`);
/// - `area_scale` (`<f8`, scalar) and `mesh_checksum` (`<u8`, scalar).
///
/// Written atomically like every output ([`super::atomic`]).
///
/// # Errors
/// [`SpectrumFileError::Invalid`] if `stiffness` is not `n × n` with `n = mass.len()`, the
/// record's `n` differs, or a member exceeds 4 GiB; [`SpectrumFileError::Io`].
pub fn write_npz(
    path: &Path,
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<(), SpectrumFileError> {
    let bytes = npz_bytes(stiffness, mass, record, area_scale, mesh_checksum)?;
    write_atomically(path, &bytes)
}

/// [`write_npz`] staged in `tx`: the file appears when `tx` is committed.
///
/// # Errors
/// As [`write_npz`].
pub fn stage_npz(
    tx: &mut Transaction,
    path: &Path,
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<(), SpectrumFileError> {
    let bytes = npz_bytes(stiffness, mass, record, area_scale, mesh_checksum)?;
    tx.write_bytes(path, &bytes)
        .map_err(|source| SpectrumFileError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// The bytes of [`write_npz`]'s archive.
fn npz_bytes(
    stiffness: &CsMat<f64>,
    mass: &[f64],
    record: Option<&SpectrumRecord>,
    area_scale: f64,
    mesh_checksum: u64,
) -> Result<Vec<u8>, SpectrumFileError> {
    let n = mass.len();
    if stiffness.rows() != n || stiffness.cols() != n {
        return Err(SpectrumFileError::Invalid("stiffness is not n × n"));
    }
    if record.is_some_and(|r| r.n() != n) {
        return Err(SpectrumFileError::Invalid("spectrum has a different n"));
    }
    let csc = if stiffness.is_csc() {
        stiffness.clone()
    } else {
        stiffness.to_csc()
    };
    let indptr: Vec<usize> = (0..=n).map(|c| csc.indptr().index(c)).collect();
    let mut members = vec![
        (
            "L_data.npy".to_string(),
            npy(
                "<f8",
                &[csc.nnz()],
                false,
                &le_f64(csc.data().iter().copied()),
            ),
        ),
        (
            "L_indices.npy".to_string(),
            npy(
                "<i8",
                &[csc.nnz()],
                false,
                &le_i64(csc.indices().iter().copied()),
            ),
        ),
        (
            "L_indptr.npy".to_string(),
            npy("<i8", &[n + 1], false, &le_i64(indptr)),
        ),
        (
            "L_shape.npy".to_string(),
            npy("<i8", &[2], false, &le_i64([n, n])),
        ),
        (
            "M_diag.npy".to_string(),
            npy("<f8", &[n], false, &le_f64(mass.iter().copied())),
        ),
        (
            "area_scale.npy".to_string(),
            npy("<f8", &[], false, &area_scale.to_le_bytes()),
        ),
        (
            "mesh_checksum.npy".to_string(),
            npy("<u8", &[], false, &mesh_checksum.to_le_bytes()),
        ),
    ];
    if let Some(r) = record {
        let k = r.k();
        members.push((
            "eigenvalues.npy".to_string(),
            npy("<f8", &[k], false, &le_f64(r.values.iter().copied())),
        ));
        members.push((
            "residuals.npy".to_string(),
            npy("<f8", &[k], false, &le_f64(r.residuals.iter().copied())),
        ));
        let data = le_f64((0..k).flat_map(|j| (0..n).map(move |i| r.vectors[(i, j)])));
        members.push((
            "eigenvectors.npy".to_string(),
            npy("<f8", &[n, k], true, &data),
        ));
    }
    zip_stored(&members)
}

/// [`write_bytes_atomic`] with the file named in the error.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SpectrumFileError> {
    write_bytes_atomic(path, bytes).map_err(|source| SpectrumFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}
