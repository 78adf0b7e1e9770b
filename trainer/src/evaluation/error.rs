//! The evaluation's error type: every failure of preparing shapes, fitting methods and evaluating
//! pairs, each naming the shape it concerns.

/// Errors of the experiment pipeline, each naming the shape it concerns.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// Computing a spectrum failed.
    #[error("{shape}: {source}")]
    Spectrum {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::geometry::spectrum::ComputeError,
    },
    /// Reading or writing a cached spectrum failed.
    #[error("{shape}: spectrum cache: {source}")]
    Cache {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::geometry::spectrum::SpectrumFileError,
    },
    /// Geodesic distances failed.
    #[error("{shape}: geodesics: {source}")]
    Geodesic {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::geometry::geodesic::GeodesicError,
    },
    /// Encoding failed.
    #[error("{shape}: {source}")]
    Codes {
        /// The shape.
        shape: String,
        /// Why.
        source: crate::encoding::codes::CodesError,
    },
    /// The training data could not be built.
    #[error(transparent)]
    TrainingData(#[from] crate::learning::data::TrainingDataError),
    /// The configuration cannot work (for example fewer than two training shapes).
    #[error("{0}")]
    Config(String),
    /// Interrupted by [`crate::geometry::interrupt::request`] (SIGINT in `lbssd`).
    #[error(transparent)]
    Interrupted(#[from] crate::geometry::interrupt::Interrupted),
}
