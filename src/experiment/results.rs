//! The results store: what `mislab run` writes under `results/<name>/`
//! and what plotting and checking read (they never render). The layout:
//!
//! ```text
//! summary.json, spec.json
//! reference/{mean,variance}.exr          I*_p and the variance of that mean
//! estimators/<slug>/{mean,variance,mse,relmse,bias,max_sample}.exr
//! estimators/<slug>/run0.exr             the first run's image alone
//! pyramid/<C[i,j]>/{unweighted,weighted}/{mean,variance}.exr, pyramid/<C[i,j]>/weight.exr
//! pyramid/<C[i,j]>/unweighted/second_moment.exr
//! classes/c<k>/reference/{mean,variance}.exr, classes/c<k>/estimators/<slug>/{mean,variance}.exr
//! ```
//! `variance` is the variance of ONE run's estimate, s²_p = Σ_r (I_{p,r} −
//! m_p)² / (R − 1); the reference's `variance` is that of its mean.
//! `second_moment` is the variance oracle of `check`: the balance-mixture
//! estimate M_p of E(X²) for one pass's pixel estimate X of `C[i,j]` alone
//! (`bdpt::oracle_terms`), averaged over the passes of all runs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::Spec;
use crate::image::{read_exr, write_bytes_atomically, Image};
use crate::scene::SceneFacts;

/// Reading figures that JSON holds as null: serde_json writes a NaN or
/// an infinity (the efficiency of an estimator with zero error, 1/0) as
/// null, and these read it back as NaN, which reports show as "n/a".
pub mod nullable {
    use serde::{Deserialize, Deserializer};

    fn or_nan(x: Option<f64>) -> f64 {
        x.unwrap_or(f64::NAN)
    }

    pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Option::<f64>::deserialize(d).map(or_nan)
    }

    pub fn rgb<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        <[Option<f64>; 3]>::deserialize(d).map(|a| a.map(or_nan))
    }

    pub fn list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Option<f64>>::deserialize(d).map(|v| v.into_iter().map(or_nan).collect())
    }
}

/// File-name form of an estimator name: `:` becomes `-`.
pub fn slug(name: &str) -> String {
    name.replace(':', "-")
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReferenceInfo {
    pub estimator: String,
    pub spp: u32,
    /// Independent batches the reference was rendered in (its variance).
    pub batches: u32,
    /// Hash of everything the reference depends on.
    pub key: String,
    /// "rendered", "cached" or `"file:<path>"`.
    pub source: String,
    #[serde(deserialize_with = "nullable::rgb")]
    pub mean: [f64; 3],
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Timing {
    #[serde(deserialize_with = "nullable::f64")]
    pub median_s: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub min_s: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub max_s: f64,
    #[serde(deserialize_with = "nullable::list")]
    pub per_run_s: Vec<f64>,
    /// True when the time is that of a pass shared with other outputs
    /// (stores before the pyramid pass was timed apart).
    pub shared_pass: bool,
}

/// One point of a convergence curve: the runs' images after `spp` passes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ConvergencePoint {
    pub spp: u32,
    /// Median over runs of the time to reach this many passes.
    #[serde(deserialize_with = "nullable::f64")]
    pub time_s: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub mse: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub rel_mse: f64,
    /// Every run's MSE, relMSE and time at this point (the spread bands
    /// of the convergence chart; empty in older stores).
    #[serde(default)]
    pub runs_mse: Vec<f64>,
    #[serde(default)]
    pub runs_rel_mse: Vec<f64>,
    #[serde(default)]
    pub runs_time_s: Vec<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EstimatorSummary {
    pub name: String,
    pub slug: String,
    #[serde(deserialize_with = "nullable::rgb")]
    pub image_mean: [f64; 3],
    /// Mean over pixels and channels of the one-run variance s²_p.
    #[serde(deserialize_with = "nullable::f64")]
    pub variance_mean: f64,
    /// Mean over pixels and channels of the per-pixel MSE.
    #[serde(deserialize_with = "nullable::f64")]
    pub mse: f64,
    /// Mean over pixels and channels of the per-pixel relMSE.
    #[serde(deserialize_with = "nullable::f64")]
    pub rel_mse: f64,
    /// Mean over pixels and channels of m_p − I*_p, and its standard error.
    #[serde(deserialize_with = "nullable::f64")]
    pub bias: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub bias_se: f64,
    pub time: Timing,
    /// 1 / (relMSE · median time).
    #[serde(deserialize_with = "nullable::f64")]
    pub efficiency: f64,
    /// 1 / (MSE · median time).
    #[serde(deserialize_with = "nullable::f64")]
    pub efficiency_mse: f64,
    /// efficiency / the best efficiency of the experiment.
    #[serde(deserialize_with = "nullable::f64")]
    pub relative_efficiency: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub rays_per_run: f64,
    pub nonfinite: u64,
    /// max over pixels of (largest single-run value / mean): a heavy-tail warning figure.
    #[serde(deserialize_with = "nullable::f64")]
    pub max_sample_ratio: f64,
    pub notes: Vec<String>,
    pub convergence: Vec<ConvergencePoint>,
    /// `optimal` / `variance-aware`: the pilot's time and its share of
    /// `time` (which includes it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pilot: Option<super::pilot_cost::PilotSummary>,
    /// Per path length, the one-run variance of the estimator's length-n
    /// image (experiments that list `optimal`, and the pyramid's owner).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lengths: Vec<super::optimum::LengthVariance>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StrategySummary {
    pub name: String,
    pub i: i32,
    pub j: i32,
    pub s: i32,
    pub t: i32,
    pub n: i32,
    #[serde(deserialize_with = "nullable::rgb")]
    pub unweighted_mean: [f64; 3],
    #[serde(deserialize_with = "nullable::rgb")]
    pub weighted_mean: [f64; 3],
    #[serde(deserialize_with = "nullable::f64")]
    pub unweighted_variance_mean: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub weighted_variance_mean: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PyramidSummary {
    /// The estimator whose weights the weighted images carry.
    pub estimator: String,
    pub strategies: Vec<StrategySummary>,
    /// Whether `unweighted/second_moment.exr` (the variance oracle of
    /// `check`) was written for every strategy.
    #[serde(default)]
    pub oracle: bool,
    /// Seconds of each run's pyramid pass (the estimator with every
    /// strategy's accumulation), timed apart from the estimator's own run
    /// (empty in older stores, where the estimator's time included it).
    #[serde(default)]
    pub pass_per_run_s: Vec<f64>,
    /// Per path length, the variance of the estimator's length-n image
    /// split into the strategies' own variances and their covariances
    /// (`experiment::decomposition`; empty in older stores).
    #[serde(default)]
    pub decomposition: Vec<super::decomposition::LengthDecomposition>,
}

/// Version of the store's layout and of `summary.json`. A reader refuses
/// a store of another version (`Results::load`); `mislab check SPEC`
/// runs such a store again. 1: the first versioned store (scene identity
/// and facts recorded, so that no reader loads the scene).
pub const SCHEMA_VERSION: u32 = 1;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// [`SCHEMA_VERSION`] of the mislab that wrote it.
    pub schema_version: u32,
    pub mislab_version: String,
    /// `transport::TRANSPORT_VERSION` of the renderer that wrote it (stored
    /// results of another version are stale).
    #[serde(default)]
    pub transport_version: String,
    pub experiment: String,
    /// The scene's name.
    pub scene: String,
    /// `SceneSource::identity`: `builtin:<name>` or `file:<path>#<hash>`.
    pub scene_id: String,
    /// What readers need to know about the scene (delta materials, the
    /// analytic answer), so that none of them loads it.
    pub scene_facts: SceneFacts,
    pub width: u32,
    pub height: u32,
    pub max_vertices: u32,
    /// Samples per pixel of one run.
    pub spp: u32,
    /// R, completed runs.
    pub runs: u32,
    pub seed: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub epsilon: f64,
    pub pinhole: bool,
    pub reference: ReferenceInfo,
    pub estimators: Vec<EstimatorSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pyramid: Option<PyramidSummary>,
    pub timings_note: String,
    /// With the spec's `path_classes`: per class ("other" last) the
    /// figures of the reference and of every estimator
    /// (`experiment::classes`); absent without.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path_classes: Vec<super::classes::ClassSummary>,
    /// With `optimal` in the experiment: every estimator's variance (whole
    /// image and per length), relMSE and efficiency over optimal's
    /// (`experiment::optimum`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimum: Option<Vec<super::optimum::OptimumRow>>,
}

impl Summary {
    /// Writes `dir/summary.json` (atomically).
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_bytes_atomically(
            &dir.join("summary.json"),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )
    }
}

/// A results folder, opened for reading.
pub struct Results {
    pub dir: PathBuf,
    pub summary: Summary,
}

impl Results {
    /// Opens `dir/summary.json`; errors name the file (and the JSON line
    /// and column). A summary of another schema version (or none: written
    /// before the store was versioned) is refused with what to do.
    pub fn load(dir: &Path) -> Result<Results> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "cannot read {} (is this a results folder? run `mislab run` first)",
                path.display()
            )
        })?;
        let corrupt = |e: serde_json::Error| {
            anyhow::anyhow!(
                "{}:{}:{}: corrupt summary: {e}",
                path.display(),
                e.line(),
                e.column()
            )
        };
        #[derive(Deserialize)]
        struct Version {
            schema_version: Option<u32>,
        }
        let version: Version = serde_json::from_str(&text).map_err(corrupt)?;
        if version.schema_version != Some(SCHEMA_VERSION) {
            let found = version
                .schema_version
                .map_or("no schema version (an older mislab)".to_string(), |v| {
                    format!("schema version {v}")
                });
            anyhow::bail!(
                "{} has {found}, this mislab reads version {SCHEMA_VERSION}: run the experiment again (`mislab run SPEC`, or `mislab check SPEC`, which reruns it)",
                path.display()
            );
        }
        let summary: Summary = serde_json::from_str(&text).map_err(corrupt)?;
        Ok(Results {
            dir: dir.to_path_buf(),
            summary,
        })
    }

    /// Is `dir` a store of this schema and transport version, with the
    /// variance oracle wherever it has a pyramid, written from exactly
    /// `spec` (its `spec.json`)? `mislab check SPEC` reruns it otherwise.
    pub fn is_current(dir: &Path, spec: &Spec) -> bool {
        let stored = std::fs::read_to_string(dir.join("spec.json"))
            .ok()
            .and_then(|t| Spec::parse(&t, "stored spec.json").ok());
        let current = Results::load(dir).is_ok_and(|r| {
            r.summary.transport_version == crate::transport::TRANSPORT_VERSION
                && r.summary.pyramid.as_ref().is_none_or(|p| p.oracle)
        });
        stored.as_ref() == Some(spec) && current
    }

    /// Reads an EXR of the store by its path relative to the folder.
    pub fn image(&self, rel: &str) -> Result<Image> {
        let path = self.dir.join(rel);
        let img =
            read_exr(&path).with_context(|| format!("reading results image {}", path.display()))?;
        if (img.width, img.height) != (self.summary.width, self.summary.height) {
            anyhow::bail!(
                "{}: {}x{} image in a {}x{} experiment",
                path.display(),
                img.width,
                img.height,
                self.summary.width,
                self.summary.height
            );
        }
        Ok(img)
    }

    /// `estimators/<slug>/<what>.exr` of estimator `name`.
    pub fn estimator_image(&self, name: &str, what: &str) -> Result<Image> {
        self.image(&format!("estimators/{}/{what}.exr", slug(name)))
    }

    /// `pyramid/<C[i,j]>/<kind>/<what>.exr` (kind: unweighted | weighted),
    /// or `pyramid/<C[i,j]>/weight.exr` when `kind` is "weight".
    pub fn pyramid_image(&self, strategy: &str, kind: &str, what: &str) -> Result<Image> {
        if kind == "weight" {
            self.image(&format!("pyramid/{strategy}/weight.exr"))
        } else {
            self.image(&format!("pyramid/{strategy}/{kind}/{what}.exr"))
        }
    }
}
