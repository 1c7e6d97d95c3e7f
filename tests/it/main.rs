//! The integration tests, one test binary with a module per subject (one
//! link of the library instead of one per file; README "Tests").
//!
//! Run one subject with `cargo test --release --test it <module>::`, e.g.
//! `cargo test --release --test it furnace::`. The statistical tests state
//! their seed and significance level in their own module docs.

mod common;
#[allow(dead_code)]
#[path = "../../src/cli/compare.rs"]
mod compare;

mod browser;
mod builtin;
mod bvh;
mod check;
mod check_power;
mod classes;
mod cli;
mod coated_diffuse;
mod conductor;
mod covariance;
mod experiment;
mod furnace;
mod fuzz;
mod golden;
mod infinite_light;
mod lights_camera;
mod materials;
mod mis_weights;
mod optimal;
mod oracle;
mod pbrt;
mod pbrt_materials;
mod pbrt_spectra;
mod pbrt_textures;
mod plot;
mod point_light;
mod regression;
mod sampling;
mod shard;
mod store_cli;
mod store_resume;
mod store_safety;
mod strategies;
mod validation;
mod validation_pbrt;
