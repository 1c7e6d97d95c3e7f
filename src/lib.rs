//! mislab: a research harness for bidirectional path tracing.
//!
//! Every sampling strategy C_{i,j} (NOTATION.md) and every way of
//! combining them, rendered, measured and checked. Module map:
//! `math`, `rng`, `sampling` (warps) → `geometry` (shapes, BVH) →
//! `material`, `light`, `camera` → `scene` (built-ins, pbrt-v4 loader) →
//! `transport` (walks, strategies, MIS, render loop) → `image` (EXR/PNG);
//! `metrics`: image difference metrics (MSE, relMSE, MAE, FLIP).

// `!(x > 0.0)` is used on purpose throughout: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod camera;
pub mod check;
pub mod experiment;
pub mod geometry;
pub mod image;
pub mod light;
pub mod material;
pub mod math;
pub mod metrics;
pub mod plot;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod stats;
pub mod transport;
