//! An experiment prepared for running: the validated spec, its scene with
//! the spec's settings applied (`settings::Overrides::apply`, the same
//! limits as the command line's), the scene's identity, and what follows
//! from them: the estimators, the pyramid's strategies and owner, and the
//! pass counts of the convergence curve. One value instead of loose
//! arguments for the reference, the runs and the store.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::Spec;
use crate::scene::{self, Scene};
use crate::settings::{Settings, Source};
use crate::transport::mis::Combination;
use crate::transport::pilot::needs_pilot;
use crate::transport::render::pyramid_strategies;
use crate::transport::{Estimator, Strategy};

pub struct Prepared {
    pub spec: Spec,
    /// The folder relative paths of the spec start from.
    pub spec_dir: Option<PathBuf>,
    /// The scene, the spec's resolution and camera applied.
    pub scene: Scene,
    /// `SceneSource::identity`: in the reference key, the checkpoints'
    /// spec hash and summary.json.
    pub scene_id: String,
    pub settings: Settings,
    pub estimators: Vec<Estimator>,
    /// Index of the estimator whose runs also accumulate the pyramid.
    pub pyramid_owner: Option<usize>,
    /// The pyramid's strategies (i, j), empty without a pyramid.
    pub strategies: Vec<Strategy>,
    /// Pass counts of the convergence curve: 1, 2, 4, …, spp.
    pub levels: Vec<u32>,
    /// The spec's path classes, compiled (`lpe`); None without.
    pub classes: Option<std::sync::Arc<crate::lpe::PathClasses>>,
}

impl Prepared {
    /// Validates `spec`, resolves and loads its scene (paths relative to
    /// `spec_dir`) and applies its settings.
    pub fn new(spec: &Spec, spec_dir: Option<&Path>) -> Result<Prepared> {
        spec.validate()?;
        let source = scene::resolve(&spec.scene, spec_dir)?;
        let scene_id = source.identity()?;
        let mut scene = source.load()?;
        let settings = spec.overrides().apply(&mut scene, Source::Spec)?;
        let estimators = spec.parsed_estimators();
        let pyramid_owner = (spec.pyramid.then(|| pyramid_owner(&estimators)))
            .filter(|&k| !needs_pilot(estimators[k].rule()));
        let strategies = if spec.pyramid {
            pyramid_strategies(settings.max_vertices)
        } else {
            Vec::new()
        };
        let classes = spec.compiled_classes()?.map(std::sync::Arc::new);
        Ok(Prepared {
            classes,
            spec: spec.clone(),
            spec_dir: spec_dir.map(Path::to_path_buf),
            scene,
            scene_id,
            levels: levels(settings.spp),
            settings,
            estimators,
            pyramid_owner,
            strategies,
        })
    }

    /// Whether every estimator also accumulates its per-length images
    /// (`RenderSettings::lengths`): when the experiment lists `optimal`,
    /// for the distance to the optimum per length (`experiment::optimum`).
    pub fn per_length(&self) -> bool {
        (self.estimators.iter()).any(|e| e.name() == super::optimum::OPTIMUM)
    }

    /// The number of path lengths n = 2..=max_vertices.
    pub fn lengths(&self) -> usize {
        self.max_vertices().saturating_sub(1) as usize
    }

    pub fn max_vertices(&self) -> u32 {
        self.settings.max_vertices
    }

    /// (width, height) of the images.
    pub fn size(&self) -> (u32, u32) {
        (self.settings.width, self.settings.height)
    }

    /// K + 1 path classes ("other" included), 0 without path classes.
    pub fn class_count(&self) -> usize {
        self.classes.as_ref().map_or(0, |c| c.count())
    }

    pub fn pixels(&self) -> usize {
        self.settings.width as usize * self.settings.height as usize
    }

    /// A path given in the spec (`Spec::resolve`).
    pub fn resolve(&self, p: &str) -> PathBuf {
        self.spec.resolve(p, self.spec_dir.as_deref())
    }
}

/// Pass counts of the convergence curve: 1, 2, 4, …, spp.
fn levels(spp: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (0..32)
        .map(|k| 1u32 << k)
        .take_while(|&k| k < spp)
        .collect();
    v.push(spp);
    v
}

/// Which estimator carries the pyramid: `balance` when listed, else the
/// first combination without a pilot in the list, else the first
/// estimator.
fn pyramid_owner(ests: &[Estimator]) -> usize {
    ests.iter()
        .position(|e| e.rule() == Some(Combination::Balance))
        .or_else(|| (ests.iter()).position(|e| e.rule().is_some() && !needs_pilot(e.rule())))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pyramid_rides_on_balance_when_listed() {
        let ests = |names: &[&str]| {
            names
                .iter()
                .map(|n| Estimator::parse(n).unwrap())
                .collect::<Vec<_>>()
        };
        assert_eq!(pyramid_owner(&ests(&["pt", "uniform", "balance"])), 2);
        assert_eq!(pyramid_owner(&ests(&["pt", "uniform", "power"])), 1);
        assert_eq!(pyramid_owner(&ests(&["pt", "optimal", "power"])), 2);
        assert_eq!(pyramid_owner(&ests(&["pt", "nee"])), 0);
        assert_eq!(levels(16), vec![1, 2, 4, 8, 16]);
        assert_eq!(levels(6), vec![1, 2, 4, 6]);
    }
}
