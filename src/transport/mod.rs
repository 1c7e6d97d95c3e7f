//! Light transport: the two random walks (`walk`: eye subpath y_0..y_k,
//! light subpath x_0..x_{k*}) with the lecture's Russian roulette, the
//! strategies C_{i,j} that join them (`bdpt`), the MIS weights that combine
//! them (`mis`: the product form and the generic rules; `recursive`: O(1)
//! balance and power weights from sums carried along the subpaths), the
//! strategy type C_{i,j} (`strategy`), the estimator names
//! (`estimator`), what a render asks of the strategies (`plan`), the render
//! loop with its film (`render`), the pilot-based optimal and
//! variance-aware weights (`optimal`: formulas, `pilot`: the pilot), the
//! path class of a contribution (`classes`, README "Path classes") and the
//! fault injection of the negative controls (`defect`, feature
//! `negative-controls`).

pub mod bdpt;
mod classes;
pub mod defect;
pub mod estimator;
pub mod mis;
pub mod optimal;
pub mod pilot;
pub mod plan;
pub mod recursive;
pub mod render;
pub mod strategy;
pub mod tape;
pub mod vertex;
mod walk;

pub use estimator::Estimator;
pub use render::{render, RenderOutput, RenderSettings};
pub use strategy::Strategy;

/// Version of what the transport code estimates. Bump it whenever a change
/// can alter rendered values: cached references are keyed by it.
pub const TRANSPORT_VERSION: &str = "4";
