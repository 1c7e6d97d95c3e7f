//! Running an experiment: R independent seeded runs of every estimator,
//! streaming per-pixel accumulators, the reference, the results store.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::Spec;
use crate::transport::bdpt::Defect;

/// How to run (not part of the spec).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Results folder; default `results/<name>`.
    pub out: Option<PathBuf>,
    /// Continue from the last completed run of an interrupted experiment.
    pub resume: bool,
    /// No progress bars.
    pub quiet: bool,
    /// Refuse to start when the accumulators would need more (MiB).
    pub max_memory_mib: Option<u64>,
    /// Where references are cached; default `results/references`.
    pub references: Option<PathBuf>,
    /// Test-only injected defect (negative controls); never from a spec.
    #[doc(hidden)]
    pub defect: Defect,
}

/// Runs `spec` (paths in it relative to `spec_dir`) and returns the
/// results folder.
pub fn run(spec: &Spec, spec_dir: Option<&Path>, opts: &RunOptions) -> Result<PathBuf> {
    let _ = (spec, spec_dir, opts);
    todo!("lead")
}
