//! What `check` reads: the estimates of a results store (RESULTS.md),
//! independent of the files, so that tests can also build them in memory.

use anyhow::{Context, Result};

use super::stats::Estimate;
use crate::experiment::Results;
use crate::image::Image;
use crate::scene::builtin::{FURNACE_ALBEDO, FURNACE_LE};
use crate::transport::Estimator;

/// One estimator of the experiment.
#[derive(Clone, Debug)]
pub struct EstimatorData {
    pub name: String,
    pub estimate: Estimate,
    /// Largest single-run value per pixel (test 4), if stored.
    pub max_sample: Option<Image>,
    pub nonfinite: u64,
}

/// One strategy C[i,j] of the pyramid pass.
#[derive(Clone, Debug)]
pub struct StrategyData {
    pub i: i32,
    pub j: i32,
    pub unweighted: Estimate,
    /// Weighted by the pyramid's estimator, if stored.
    pub weighted: Option<Estimate>,
}

impl StrategyData {
    pub fn name(&self) -> String {
        format!("C[{},{}]", self.i, self.j)
    }
    /// Number of path vertices n = i + j + 2.
    pub fn n(&self) -> u32 {
        (self.i + self.j + 2) as u32
    }
}

/// The closed form of a furnace: a path of n vertices contributes Le·a^(n−2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Furnace {
    pub le: f64,
    pub albedo: f64,
}

impl Furnace {
    /// Le·a^(n−2).
    pub fn per_length(&self, n: u32) -> f64 {
        self.le * self.albedo.powi(n as i32 - 2)
    }
}

/// Everything the four tests need.
#[derive(Clone, Debug)]
pub struct CheckInput {
    pub experiment: String,
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub max_vertices: u32,
    pub runs: u32,
    pub spp: u32,
    pub pinhole: bool,
    /// The reference I* with the variance of its mean, and its estimator.
    pub reference: Option<(String, Estimate)>,
    pub estimators: Vec<EstimatorData>,
    pub pyramid: Vec<StrategyData>,
    /// Does the scene have delta materials (strategies then cover
    /// different paths)? None when the scene could not be loaded.
    pub has_delta: Option<bool>,
    /// The closed form, when the scene is the built-in furnace.
    pub furnace: Option<Furnace>,
    /// Things the reader should know (skipped parts).
    pub notes: Vec<String>,
}

/// The lengths n ∈ 2..=max_vertices whose paths `estimator` can produce
/// in a scene without delta materials (with a pinhole, C[n−1,−1] produces
/// nothing; a single strategy only its own length). None for names that
/// do not parse.
pub fn covered_lengths(estimator: &str, pinhole: bool, max_vertices: u32) -> Option<Vec<u32>> {
    let e = Estimator::parse(estimator).ok()?;
    Some(
        (2..=max_vertices)
            .filter(|&n| match e {
                Estimator::Strategy { i, j } => (i + j + 2) as u32 == n && !(pinhole && j == -1),
                Estimator::Combined(_) => true,
                _ => !(pinhole && e.chosen(n as usize) == Some(n as usize)),
            })
            .collect(),
    )
}

/// Does `estimator` cover every path (so that it estimates the same image
/// as the reference)? Uses the estimator's own coverage rules.
pub fn covers_everything(
    estimator: &str,
    pinhole: bool,
    has_delta: bool,
    max_vertices: u32,
) -> bool {
    match Estimator::parse(estimator) {
        Ok(e) => e
            .coverage_notes(pinhole, has_delta, max_vertices)
            .is_empty(),
        Err(_) => false,
    }
}

impl CheckInput {
    /// Reads a results store. Missing optional images (max_sample,
    /// weighted pyramid) are tolerated and noted.
    pub fn load(results: &Results) -> Result<CheckInput> {
        let s = &results.summary;
        let mut notes = Vec::new();
        let reference = {
            let mean = results.image("reference/mean.exr")?;
            let var = match results.image("reference/variance.exr") {
                Ok(v) => v,
                Err(e) => {
                    notes.push(format!("reference variance unreadable ({e:#}); taken as 0"));
                    Image::new(s.width, s.height)
                }
            };
            let dof = s.reference.batches.saturating_sub(1) as f64;
            (
                s.reference.estimator.clone(),
                Estimate {
                    mean,
                    var_mean: var,
                    dof,
                },
            )
        };
        let mut estimators = Vec::new();
        for e in &s.estimators {
            let mean = results.estimator_image(&e.name, "mean")?;
            let var = results.estimator_image(&e.name, "variance")?;
            let max_sample = results.estimator_image(&e.name, "max_sample").ok();
            estimators.push(EstimatorData {
                name: e.name.clone(),
                estimate: Estimate::from_runs(mean, &var, s.runs),
                max_sample,
                nonfinite: e.nonfinite,
            });
        }
        let mut pyramid = Vec::new();
        if let Some(p) = &s.pyramid {
            for st in &p.strategies {
                let mean = results.pyramid_image(&st.name, "unweighted", "mean")?;
                let var = results.pyramid_image(&st.name, "unweighted", "variance")?;
                let weighted = match (
                    results.pyramid_image(&st.name, "weighted", "mean"),
                    results.pyramid_image(&st.name, "weighted", "variance"),
                ) {
                    (Ok(m), Ok(v)) => Some(Estimate::from_runs(m, &v, s.runs)),
                    _ => None,
                };
                pyramid.push(StrategyData {
                    i: st.i,
                    j: st.j,
                    unweighted: Estimate::from_runs(mean, &var, s.runs),
                    weighted,
                });
            }
        }
        let (has_delta, furnace) = scene_facts(&s.scene, &mut notes);
        Ok(CheckInput {
            experiment: s.experiment.clone(),
            scene: s.scene.clone(),
            width: s.width,
            height: s.height,
            max_vertices: s.max_vertices,
            runs: s.runs,
            spp: s.spp,
            pinhole: s.pinhole,
            reference: Some(reference),
            estimators,
            pyramid,
            has_delta,
            furnace,
            notes,
        })
    }
}

/// Whether the scene has delta materials, and its closed form if it is
/// the built-in furnace (loads the scene; never renders).
pub fn scene_facts(scene: &str, notes: &mut Vec<String>) -> (Option<bool>, Option<Furnace>) {
    if scene == "furnace" {
        let f = Furnace {
            le: FURNACE_LE as f64,
            albedo: FURNACE_ALBEDO as f64,
        };
        return (Some(false), Some(f));
    }
    match crate::scene::load_scene(scene).with_context(|| format!("loading scene '{scene}'")) {
        Ok(sc) => (Some(sc.has_delta_material()), None),
        Err(e) => {
            notes.push(format!(
                "scene unavailable ({e:#}): test 2 skipped, coverage taken from the estimator names"
            ));
            (None, None)
        }
    }
}
