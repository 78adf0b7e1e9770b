//! Dense correspondences from the trainer's descriptors: [`Codes`] or real-valued rows in,
//! [`crate::geometry::refine::mapping::correspond`] (initial map with the orientation cue,
//! ZoomOut, mirror check) out. `lbssd correspond`, the map rows of `lbssd eval` and
//! `lbssd.correspond` run this; the browser's geometry module calls the same geometry function
//! with the core module's codes. This module owns only the conversion of codes to sign rows
//! ([`Codes::signs`]); the pipeline, its parameters and its errors are lbssd-geometry's
//! (re-exported here).

use crate::encoding::codes::Codes;
use crate::geometry::refine::mapping::{self, Start as GeoStart};
pub use crate::geometry::refine::mapping::{
    CorrespondParams, Correspondence, FmapStart, MapError, MapShape, OrientationCue, RefineStart,
};
use faer::{Mat, MatRef};

/// A shape's descriptors for the initial map.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// Binary codes (Hamming nearest neighbours).
    Codes(&'a Codes),
    /// Real-valued descriptors, `#V × d` (Euclidean nearest neighbours).
    Real(MatRef<'a, f64>),
}

/// The correspondence `A → B` from descriptors `start_a`, `start_b`: codes become their sign
/// rows ([`Codes::signs`]), then [`mapping::correspond`] runs (see its docs).
///
/// # Errors
/// As [`mapping::correspond`]: [`MapError::Orientation`] when the cue is on and a mesh is not
/// consistently oriented; [`MapError::Descriptors`] / [`MapError::Length`] for mismatched
/// inputs; [`MapError::Refine`] (too few eigenpairs for the schedule, interrupted).
pub fn correspond(
    a: &MapShape<'_>,
    b: &MapShape<'_>,
    start_a: Start<'_>,
    start_b: Start<'_>,
    params: &CorrespondParams,
) -> Result<Correspondence, MapError> {
    /// A start's rows: codes as owned sign rows, real rows borrowed.
    enum Rows<'r> {
        Signs(Mat<f64>),
        Real(MatRef<'r, f64>),
    }
    fn rows<'r>(s: Start<'r>) -> Rows<'r> {
        match s {
            Start::Codes(c) => Rows::Signs(c.signs()),
            Start::Real(r) => Rows::Real(r),
        }
    }
    fn geo<'r>(r: &'r Rows<'_>) -> GeoStart<'r> {
        match r {
            Rows::Signs(m) => GeoStart::Signs(m.as_ref()),
            Rows::Real(m) => GeoStart::Real(*m),
        }
    }
    let (ra, rb) = (rows(start_a), rows(start_b));
    mapping::correspond(a, b, geo(&ra), geo(&rb), params)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encoding::codes::Codes;
    use lbssd_core::SplitMix64;

    #[test]
    fn sign_rows_of_codes_are_the_ones_of_their_core_bytes() {
        // What the browser passes (the core's serialised bytes) gives the rows the CLI uses.
        let mut rng = SplitMix64(11);
        let v: Vec<u32> = (0..37).map(|_| rng.next_u64() as u32).collect();
        let codes = Codes::B32(v.clone());
        let bytes: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
        let from_bytes = mapping::signs_from_bytes(&bytes, 32, 37).unwrap();
        assert_eq!(codes.signs(), from_bytes);
    }
}
