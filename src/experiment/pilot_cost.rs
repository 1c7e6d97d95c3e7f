//! The pilot of `optimal` and `variance-aware` in the results store
//! (docs/estimators.md): its share of the estimator's time T (the pilot
//! is part of every run, so every efficiency 1/(relMSE·T) already pays
//! for it; `summary.json` reports the share apart) and its tables of the
//! first run as EXRs, `estimators/<slug>/pilot/<kind>.n<n>.C[i,j].exr`
//! (α of `optimal` per channel, the factors v of `variance-aware`).

use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::results::slug;
use crate::transport::pilot::PilotTables;

/// The pilot's figures of one estimator over its runs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PilotSummary {
    /// Passes of the pilot (spec field `pilot_spp`).
    pub spp: u32,
    /// Median seconds of the pilot (render and solve) per run.
    pub median_s: f64,
    /// median pilot time / median run time (the run time includes it).
    pub share: f64,
    /// Every run's pilot seconds.
    pub per_run_s: Vec<f64>,
    /// Fraction of (pixel, path length) pairs where the pilot was solved
    /// (the others fell back to balance), over all runs.
    pub solved_fraction: f64,
}

/// What one run's pilot leaves in the accumulators' header.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub(crate) struct PilotRuns {
    pub spp: u32,
    pub seconds: Vec<f64>,
    pub solved: u64,
    pub fallbacks: u64,
}

impl PilotRuns {
    pub(crate) fn add(&mut self, t: &PilotTables) {
        self.spp = t.spp;
        self.seconds.push(t.seconds);
        self.solved += t.solved;
        self.fallbacks += t.fallbacks;
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.seconds.is_empty()
    }

    /// The summary, given the median run time.
    pub(crate) fn summary(&self, median_run_s: f64) -> Option<PilotSummary> {
        if self.is_empty() {
            return None;
        }
        let median_s = crate::stats::median(&self.seconds);
        let all = (self.solved + self.fallbacks).max(1) as f64;
        Some(PilotSummary {
            spp: self.spp,
            median_s,
            share: median_s / median_run_s,
            per_run_s: self.seconds.clone(),
            solved_fraction: self.solved as f64 / all,
        })
    }
}

/// Writes the tables of a run's pilot under the estimator's folder.
pub(crate) fn write_tables(partial: &Path, name: &str, t: &PilotTables) -> Result<()> {
    let dir = partial.join("estimators").join(slug(name)).join("pilot");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (file, img) in t.images() {
        crate::image::write_exr(&dir.join(format!("{file}.exr")), &img)?;
    }
    Ok(())
}
