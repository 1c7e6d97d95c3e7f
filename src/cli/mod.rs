//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `list`: built-in scenes and estimator name forms.
//! - `experiment`: `run` and `reference` from experiment specs.
//! - `check`: statistical unbiasedness checks of a results folder.
//! - `scene`: resolves `--scene` (built-in name or scene file).

pub mod check;
pub mod experiment;
pub mod list;
pub mod render;
pub mod scene;

#[cfg(test)]
mod tests;
