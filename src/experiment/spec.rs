//! Experiment specs (`experiments/*.json`, documented in
//! `experiments/README.md`): what to render, with which estimators, how
//! many independent runs, and against which reference.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::settings::{Overrides, Source};
use crate::transport::Estimator;

/// Camera overrides.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Lens radius in scene units (0 = pinhole).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aperture: Option<f32>,
    /// Distance of the plane in focus, scene units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus_distance: Option<f32>,
}

/// How the reference image I* is obtained.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Estimator that renders it (default `balance`).
    #[serde(default = "default_reference_estimator")]
    pub estimator: String,
    /// Samples per pixel of the whole reference (default 1024).
    #[serde(default = "default_reference_spp")]
    pub spp: u32,
    /// Independent batches it is rendered in, for its per-pixel variance
    /// (default 16).
    #[serde(default = "default_batches")]
    pub batches: u32,
    /// An existing EXR to use instead of rendering (relative to the spec).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
}

fn default_reference_estimator() -> String {
    "balance".into()
}
fn default_reference_spp() -> u32 {
    1024
}
fn default_batches() -> u32 {
    16
}
fn default_epsilon() -> f64 {
    0.01
}
fn default_runs() -> u32 {
    16
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec {
            estimator: default_reference_estimator(),
            spp: default_reference_spp(),
            batches: default_batches(),
            path: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub name: String,
    /// Built-in scene name or a scene file (`scene::resolve`: relative to
    /// the spec's folder, else under `MISLAB_SCENES`).
    pub scene: String,
    /// [width, height]; default: the scene's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution: Option<[u32; 2]>,
    /// Maximum path vertices; default: the scene's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_vertices: Option<u32>,
    #[serde(default)]
    pub camera: CameraSpec,
    /// Estimator names (see `mislab list`).
    pub estimators: Vec<String>,
    /// Also store every strategy `C[i,j]` (unweighted, and weighted by
    /// `balance` when listed, else by the first combination in the list).
    #[serde(default)]
    pub pyramid: bool,
    /// Samples per pixel of one run.
    pub spp: u32,
    /// Independent runs R per estimator.
    #[serde(default = "default_runs")]
    pub runs: u32,
    #[serde(default)]
    pub reference: ReferenceSpec,
    #[serde(default)]
    pub seed: u64,
    /// ε of relMSE = MSE / (I*² + ε).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// Light path expressions, light to eye (`lpe`, README "Path
    /// classes"): every estimate is also split into these classes, first
    /// match wins, plus the implicit class "other".
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path_classes: Vec<String>,
}

impl Spec {
    /// Parses and validates a spec; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<Spec> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read experiment spec {}", path.display()))?;
        Spec::parse(&text, &path.display().to_string())
    }

    /// Parses and validates spec text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Spec> {
        let spec: Spec = serde_json::from_str(text)
            .map_err(|e| anyhow::anyhow!("{origin}:{}:{}: {e}", e.line(), e.column()))?;
        spec.validate()
            .with_context(|| format!("invalid experiment spec {origin}"))?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<()> {
        if self.name.is_empty() || self.name.contains(['/', '\\']) || self.name.starts_with('.') {
            bail!(
                "'name' must be a file name (no '/', not starting with '.'), got '{}'",
                self.name
            );
        }
        if self.estimators.is_empty() {
            bail!("'estimators' is empty: name at least one (see `mislab list`)");
        }
        for e in &self.estimators {
            Estimator::parse(e).with_context(|| "in 'estimators'".to_string())?;
        }
        let mut seen = std::collections::HashSet::new();
        for e in &self.estimators {
            if !seen.insert(Estimator::parse(e)?.name()) {
                bail!("estimator '{e}' is listed twice");
            }
        }
        Estimator::parse(&self.reference.estimator).context("in 'reference.estimator'")?;
        if self.runs < 2 {
            bail!(
                "'runs' must be at least 2 (variances need two runs), got {}",
                self.runs
            );
        }
        if self.reference.path.is_none()
            && (self.reference.batches < 2 || self.reference.spp < self.reference.batches)
        {
            bail!("'reference.batches' must be at least 2 and at most 'reference.spp'");
        }
        self.overrides().validate(Source::Spec)?;
        if !(self.epsilon > 0.0 && self.epsilon.is_finite()) {
            bail!("'epsilon' must be positive");
        }
        self.compiled_classes()?;
        Ok(())
    }

    /// The compiled `path_classes`, None when there are none; a malformed
    /// expression is an error with its column.
    pub fn compiled_classes(&self) -> Result<Option<crate::lpe::PathClasses>> {
        if self.path_classes.is_empty() {
            return Ok(None);
        }
        crate::lpe::PathClasses::compile(&self.path_classes)
            .context("in 'path_classes'")
            .map(Some)
    }

    /// The estimators, parsed.
    pub fn parsed_estimators(&self) -> Vec<Estimator> {
        self.estimators
            .iter()
            .map(|e| Estimator::parse(e).expect("validated"))
            .collect()
    }

    /// The render settings the spec sets (validated by `validate`).
    pub fn overrides(&self) -> Overrides {
        Overrides {
            resolution: self.resolution,
            max_vertices: self.max_vertices,
            spp: Some(self.spp),
            aperture: self.camera.aperture,
            focus_distance: self.camera.focus_distance,
            threads: None,
        }
    }

    /// Resolves a path given in the spec (scene file, reference EXR):
    /// `scene::find_file`, i.e. under the spec's folder, then under
    /// `MISLAB_SCENES`.
    pub fn resolve(&self, p: &str, spec_dir: Option<&Path>) -> PathBuf {
        crate::scene::find_file(p, spec_dir)
    }

    /// The results folder when none is given: `results/<name>`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results").join(&self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_errors() {
        let s = Spec::parse(
            r#"{"name":"t","scene":"furnace","estimators":["pt","balance"],"spp":4}"#,
            "t.json",
        )
        .unwrap();
        assert_eq!(
            (s.runs, s.epsilon, s.reference.spp, s.reference.batches),
            (16, 0.01, 1024, 16)
        );
        let e = Spec::parse("{\n\"name\": \"t\",\n \"scene\": 3}", "bad.json")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.json:3:"), "{e}");
        let e = Spec::parse(
            r#"{"name":"t","scene":"furnace","estimators":["pt"],"spp":4,"colour":1}"#,
            "u.json",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("unknown field `colour`") && e.contains("expected one of"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            Spec::parse(
                r#"{"name":"t","scene":"furnace","estimators":["ptt"],"spp":4}"#,
                "u.json"
            )
            .unwrap_err()
        );
        assert!(
            e.contains("unknown estimator 'ptt'") && e.contains("family:i=K"),
            "{e}"
        );
        assert!(Spec::parse(
            r#"{"name":"t","scene":"furnace","estimators":["pt"],"spp":4,"runs":1}"#,
            "u.json"
        )
        .is_err());
        let e = format!(
            "{:#}",
            Spec::parse(
                r#"{"name":"t","scene":"furnace","estimators":["pt"],"spp":4,"path_classes":["L D+ E","L (S E"]}"#,
                "u.json"
            )
            .unwrap_err()
        );
        assert!(
            e.contains("path_classes[1]") && e.contains("column 3: '(' is never closed"),
            "{e}"
        );
        assert!(Spec::parse(
            r#"{"name":"t","scene":"furnace","estimators":["bdpt","balance"],"spp":4}"#,
            "u.json"
        )
        .is_err());
    }
}
