//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `bench`: throughput and peak memory of whole renders, side by side with SmallVCM;
//!   `bench rays` (`rays`, files in `rayfile`): the BVH alone on rays from a file.
//! - `list`: built-in scenes and estimator name forms.
//! - `experiment`: `run`, `reference` and `show` from experiment specs.
//! - `compare`: two EXRs → image and block means, ratios.
//! - `plot`: charts and report of a results folder.
//! - `check`: statistical unbiasedness checks of a results folder.
//! - `merge`: the shards of a sharded experiment into its results store.
//! - `slurm`: the Slurm job array (and merge job) of a sharded experiment.
//! - `scene`: resolves `--scene` (built-in name or scene file).

pub mod bench;
pub mod check;
pub mod compare;
pub mod experiment;
pub mod list;
pub mod merge;
pub mod plot;
pub mod rayfile;
pub mod rays;
pub mod render;
pub mod scene;
pub mod slurm;

#[cfg(test)]
mod tests;
