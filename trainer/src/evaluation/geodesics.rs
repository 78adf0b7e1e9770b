//! Geodesic ground truth for evaluation: per test shape, distance fields from a class-wide
//! geodesic farthest-point sample and the shape's diameter ([`eval_geodesics`]).

use super::error::ExperimentError;
use crate::geometry::geodesic::HeatGeodesics;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::data::class_indices;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Geodesic ground truth for evaluation on one shape: distance fields (unit-area units) from a
/// class-wide sample of vertices, and the shape's diameter.
#[derive(Clone, Debug)]
pub struct EvalGeodesics {
    /// The sample vertex ids (geodesic FPS on the class's first test shape, in picking order: any
    /// prefix is itself a farthest point sample).
    pub samples: Vec<u32>,
    /// `#V × samples`: distance from each sample to every vertex, unit-area units.
    pub fields: DMatrix<f32>,
    /// Geodesic diameter estimate, unit-area units.
    pub diameter: f64,
}

/// Evaluation geodesics of every test shape: `count` geodesic farthest points of the first test
/// shape of its class (a class shares vertex ids, so the same ids serve each of its shapes), then
/// each shape's distance fields from them and its diameter. One heat-method factorisation per
/// shape.
///
/// # Errors
/// [`ExperimentError::Geodesic`] naming the shape.
pub fn eval_geodesics(
    test: &[PreparedShape],
    count: usize,
) -> Result<Vec<EvalGeodesics>, ExperimentError> {
    let solvers: Vec<HeatGeodesics> = test
        .par_iter()
        .map(|shape| {
            HeatGeodesics::new(&shape.mesh).map_err(|source| ExperimentError::Geodesic {
                shape: shape.name.clone(),
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    let class_of = class_indices(test);
    let classes = class_of.iter().max().map_or(0, |c| c + 1);
    let samples: Vec<Vec<usize>> = (0..classes)
        .into_par_iter()
        .map(|c| {
            let s = class_of
                .iter()
                .position(|&x| x == c)
                .expect("class has a shape");
            solvers[s]
                .farthest_point_sampling(count.min(test[s].mesh.vertices.len()), 0)
                .map(|(r, _)| r)
                .map_err(|source| ExperimentError::Geodesic {
                    shape: test[s].name.clone(),
                    source,
                })
        })
        .collect::<Result<_, _>>()?;
    test.par_iter()
        .zip(&solvers)
        .zip(&class_of)
        .map(|((shape, g), &c)| {
            let err = |source| ExperimentError::Geodesic {
                shape: shape.name.clone(),
                source,
            };
            let d = g.distances(&samples[c]).map_err(err)?;
            let s = shape.area_scale;
            let fields = DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| (d[(i, j)] * s) as f32);
            let (_, _, diam) = g.diameter().map_err(err)?;
            Ok(EvalGeodesics {
                samples: samples[c].iter().map(|&v| v as u32).collect(),
                fields,
                diameter: diam * s,
            })
        })
        .collect()
}
