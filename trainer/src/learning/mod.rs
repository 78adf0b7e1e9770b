//! Learning: what trains a descriptor model.
//!
//! - [`nn`]: the metric network (Eqs. 6–7) and backpropagation; [`loss`]: Eq. 9 and the working
//!   hinge variant; [`optim`]: Adam, gradient descent, the cosine schedule;
//! - [`train`]: the minibatch loop; [`pairs`]: positive and negative pairs from geodesic balls
//!   (Section 3.2); [`data`]: the training data shared by every fit;
//! - [`recipe`]: the named training configurations; [`fit`]: LBSSD and OSSD fitted on the data;
//! - [`model`]: the trained model, its `lbssd-core` form and its two encoders.
//!
//! May import: `crate::geometry` and `crate::encoding` (never formats, evaluation or cli).

pub mod data;
pub mod fit;
pub mod loss;
pub mod model;
pub mod nn;
pub mod optim;
pub mod pairs;
pub mod recipe;
pub mod train;
