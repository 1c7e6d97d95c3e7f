//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `list`: built-in scenes and estimator name forms.
//! - `experiment`: `run`, `reference` and `show` from experiment specs.
//! - `compare`: two EXRs → image and block means, ratios.
//! - `scene`: resolves `--scene` (built-in name or scene file).

pub mod compare;
pub mod experiment;
pub mod list;
pub mod render;
pub mod scene;

#[cfg(test)]
mod tests;
