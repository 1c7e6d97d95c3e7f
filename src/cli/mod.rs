//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `bench`: throughput and peak memory of whole renders (issue 8).
//! - `list`: built-in scenes and estimator name forms.
//! - `scene`: resolves `--scene` (built-in name or scene file).

pub mod bench;
pub mod list;
pub mod render;
pub mod scene;

#[cfg(test)]
mod tests;
