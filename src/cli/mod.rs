//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `bench`: throughput and peak memory of whole renders (issue 8).
//! - `list`: built-in scenes and estimator name forms.
//! - `experiment`: `run`, `reference` and `show` from experiment specs.
//! - `compare`: two EXRs → image and block means, ratios.
//! - `plot`: charts and report of a results folder.
//! - `check`: statistical unbiasedness checks of a results folder.

pub mod bench;
pub mod check;
pub mod compare;
pub mod experiment;
pub mod list;
pub mod plot;
pub mod render;

#[cfg(test)]
mod tests;
