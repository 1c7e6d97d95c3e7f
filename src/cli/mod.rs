//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `list`: built-in scenes and estimator name forms.
//! - `plot`: charts and report of a results folder.
//! - `scene`: resolves `--scene` (built-in name or scene file).

pub mod list;
pub mod plot;
pub mod render;
pub mod scene;

#[cfg(test)]
mod tests;
