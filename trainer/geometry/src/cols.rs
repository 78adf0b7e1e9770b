//! Contiguous slices of the columns of faer matrices: every matrix this crate makes is
//! column-major with unit row stride, so a column is one slice.

use faer::{MatMut, MatRef};

/// Column `j` of `m` as a slice (`m.nrows()` values).
///
/// # Panics
/// When the column is not contiguous (a view with a row stride other than 1).
pub(crate) fn col_ref(m: MatRef<'_, f64>, j: usize) -> &[f64] {
    m.col(j)
        .try_as_col_major()
        .expect("column-major storage")
        .as_slice()
}

/// Column `j` of `m` as a mutable slice (`m.nrows()` values).
///
/// # Panics
/// As [`col_ref`].
pub(crate) fn col_slice(m: MatMut<'_, f64>, j: usize) -> &mut [f64] {
    m.col_mut(j)
        .try_as_col_major_mut()
        .expect("column-major storage")
        .as_slice_mut()
}
