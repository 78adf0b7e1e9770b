//! Geodesic ground truth for evaluation: per test shape, distance fields from a class-wide
//! geodesic farthest-point sample and the shape's diameter ([`eval_geodesics`]; with template
//! ground truth, [`eval_geodesics_with`]).

use super::error::ExperimentError;
use crate::geometry::geodesic::HeatGeodesics;
use crate::geometry::spectrum::PreparedShape;
use crate::learning::data::{class_indices, farthest_candidates, Templates};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Geodesic ground truth for evaluation on one shape: distance fields (unit-area units) from a
/// class-wide sample of vertices, and the shape's diameter.
#[derive(Clone, Debug)]
pub struct EvalGeodesics {
    /// The sample vertex ids of this shape (geodesic FPS on the class's first test shape, in
    /// picking order: any prefix is itself a farthest point sample; with template ground truth,
    /// this shape's vertices at the sampled template points).
    pub samples: Vec<u32>,
    /// The template point of each sample (with the same-vertex-id ground truth, equal to
    /// `samples`): the index of the sample's query in [`super::pair::PairTruth`].
    pub points: Vec<u32>,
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
    eval_geodesics_with(test, &vec![None; test.len()], count)
}

/// [`eval_geodesics`] with template ground truth (`templates[s]`, as in
/// [`crate::learning::data::training_data_with`]): a class's samples are `count` geodesic
/// farthest template points of its first test shape, and each shape's fields start at its own
/// vertices of those template points. Shapes whose entry is `None` use the same vertex ids.
///
/// # Errors
/// [`ExperimentError::Geodesic`] naming the shape; [`ExperimentError::Config`] when
/// `templates` does not have one entry per test shape.
pub fn eval_geodesics_with(
    test: &[PreparedShape],
    templates: &Templates,
    count: usize,
) -> Result<Vec<EvalGeodesics>, ExperimentError> {
    if templates.len() != test.len() {
        return Err(ExperimentError::Config(format!(
            "{} template correspondences for {} test shapes",
            templates.len(),
            test.len()
        )));
    }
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
            let err = |source| ExperimentError::Geodesic {
                shape: test[s].name.clone(),
                source,
            };
            match &templates[s] {
                Some(points) => farthest_candidates(&solvers[s], points, count).map_err(err),
                None => solvers[s]
                    .farthest_point_sampling(count.min(test[s].mesh.vertices.len()), 0)
                    .map(|(r, _)| r)
                    .map_err(err),
            }
        })
        .collect::<Result<_, _>>()?;
    test.par_iter()
        .zip(&solvers)
        .zip(&class_of)
        .zip(templates)
        .map(|(((shape, g), &c), template)| {
            let err = |source| ExperimentError::Geodesic {
                shape: shape.name.clone(),
                source,
            };
            let sources: Vec<usize> = match template {
                Some(points) => samples[c].iter().map(|&t| points[t] as usize).collect(),
                None => samples[c].clone(),
            };
            let d = g.distances(&sources).map_err(err)?;
            let s = shape.area_scale;
            let fields = DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| (d[(i, j)] * s) as f32);
            let (_, _, diam) = g.diameter().map_err(err)?;
            Ok(EvalGeodesics {
                samples: sources.iter().map(|&v| v as u32).collect(),
                points: samples[c].iter().map(|&v| v as u32).collect(),
                fields,
                diameter: diam * s,
            })
        })
        .collect()
}
