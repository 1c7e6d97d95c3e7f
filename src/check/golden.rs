//! Golden references: regression against a trusted build (`mislab golden
//! save`, `mislab check --golden DIR`).
//!
//! Every other test of `check` compares the build with itself (its own
//! reference, its own strategies, or a closed form that few scenes have),
//! so a bias that every estimator of a new build shares passes them. A
//! golden is the run statistics of a build the user trusted, kept on disk:
//! per estimator the per-pixel run mean m_p and one-run variance s²_p over
//! its R runs, per pyramid strategy `C[i,j]` the same of its unweighted
//! image and its variance oracle M_p (`unweighted/second_moment`), with
//! the build's identity. `check --golden` then compares the current runs
//! with the golden runs by the two-sample Welch test of the other tests
//! (`suite::compare`: the whole image and every k×k block per channel,
//! the CLT guard with the variance oracle on both sides), as test
//! "golden": its groups (golden, image) and (golden, block) get their
//! Bonferroni share of α and Šidák within, like every other group.
//!
//! **Layout** of a golden folder (read back by [`Golden::load`]):
//!
//! ```text
//! golden.json                               Meta: format, key, build, runs, spp, seed
//! estimators/<slug>/{mean,variance}.exr     m_p and s²_p (one run) of every estimator
//! pyramid/<C[i,j]>/{mean,variance,second_moment}.exr   the unweighted C[i,j]
//! ```
//! (f32 EXR, lossless compression; weighted pyramid images are not kept:
//! the estimators' images are the weighted sums.)
//!
//! **Key.** What the expected images depend on: the scene (name, and its
//! file's content hash; not its path, which differs between machines),
//! resolution, maximum vertices, camera overrides, and the scene facts.
//! NOT the transport version nor the mislab version: a golden is meant
//! to outlive code changes. Runs, spp, seed and the list of estimators
//! may differ (the Welch test takes each side's own R and variance;
//! estimators and strategies in only one side are noted, not compared).
//! A different key is an error naming every differing field.
//!
//! **Independence.** Welch's test needs the two sides independent; the
//! current runs of the same spec with the same seed would be the golden's
//! own samples. `golden save` therefore renders the spec with
//! [`golden_seed`] (into its own store), and `check --golden` refuses a
//! store whose seed is the golden's.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::data::{CheckInput, EstimatorData, StrategyData};
use super::suite::{compare, Tally};
use super::welch::{Block, Estimate};
use super::{CheckConfig, Report, Test};
use crate::experiment::results::slug;
use crate::experiment::spec::CameraSpec;
use crate::experiment::{Results, Spec};
use crate::image::{read_exr, write_exr, Image};
use crate::rng::{hash_key, hash_str};
use crate::scene::Furnace;

/// Version of the golden folder's layout and of `golden.json`.
pub const GOLDEN_FORMAT: u32 = 1;

/// What the expectation of every golden image depends on (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Key {
    pub scene: String,
    /// `builtin:<name>`, or `file#<content hash>` for a scene file.
    pub scene_content: String,
    pub width: u32,
    pub height: u32,
    pub max_vertices: u32,
    pub pinhole: bool,
    /// The spec's camera overrides (aperture, focus distance).
    pub camera: CameraSpec,
    pub has_delta: bool,
    pub furnace: Option<Furnace>,
}

impl Key {
    /// The key of a results store (its summary and `spec.json`).
    pub fn of_store(results: &Results) -> Result<Key> {
        let s = &results.summary;
        let path = results.dir.join("spec.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let spec = Spec::parse(&text, &path.display().to_string())?;
        let scene_content = match s.scene_id.rsplit_once('#') {
            Some((_, hash)) if s.scene_id.starts_with("file:") => format!("file#{hash}"),
            _ => s.scene_id.clone(),
        };
        Ok(Key {
            scene: s.scene.clone(),
            scene_content,
            width: s.width,
            height: s.height,
            max_vertices: s.max_vertices,
            pinhole: s.pinhole,
            camera: spec.camera,
            has_delta: s.scene_facts.has_delta,
            furnace: s.scene_facts.analytic,
        })
    }

    /// "field: golden X, current Y" for every field that differs.
    pub fn differences(&self, current: &Key) -> Vec<String> {
        let (a, b) = (
            serde_json::to_value(self).unwrap_or_default(),
            serde_json::to_value(current).unwrap_or_default(),
        );
        let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
            return vec!["unreadable key".into()];
        };
        a.iter()
            .filter(|(k, v)| b.get(*k) != Some(*v))
            .map(|(k, v)| {
                let cur = b.get(k).map_or("none".into(), |x| x.to_string());
                format!("{k}: golden {v}, current {cur}")
            })
            .collect()
    }
}

/// The identity of the build that saved a golden.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Build {
    pub mislab_version: String,
    /// Informational only: never part of the key.
    pub transport_version: String,
    /// `git rev-parse HEAD` of the source tree the binary was built from
    /// (its manifest folder), at save time; None outside a git checkout.
    pub git_commit: Option<String>,
    /// Had that tree uncommitted changes to tracked files (tests/golden/
    /// aside, which a regeneration rewrites)?
    pub git_dirty: Option<bool>,
    /// UTC time of the save, `YYYY-MM-DDTHH:MM:SSZ`.
    pub date: String,
}

impl Build {
    /// This build, now.
    pub fn current() -> Build {
        let git = |args: &[&str]| -> Option<String> {
            let out = std::process::Command::new("git")
                .arg("-C")
                .arg(env!("CARGO_MANIFEST_DIR"))
                .args(args)
                .output()
                .ok()?;
            out.status
                .success()
                .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        };
        let git_commit = git(&["rev-parse", "HEAD"]);
        let git_dirty = git_commit
            .as_ref()
            .and(git(&[
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                ":(exclude)tests/golden",
            ]))
            .map(|s| !s.is_empty());
        Build {
            mislab_version: env!("CARGO_PKG_VERSION").into(),
            transport_version: crate::transport::TRANSPORT_VERSION.into(),
            git_commit,
            git_dirty,
            date: utc_now(),
        }
    }
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ` (civil-from-days).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// `golden.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    pub format: u32,
    pub key: Key,
    pub build: Build,
    /// The experiment the golden runs came from.
    pub experiment: String,
    /// R of the golden runs, and their spp and seed.
    pub runs: u32,
    pub spp: u32,
    pub seed: u64,
    pub estimators: Vec<String>,
    /// `C[i,j]` of the pyramid, as (i, j).
    pub strategies: Vec<(i32, i32)>,
    /// Whether every strategy has its variance oracle.
    pub oracle: bool,
}

/// A golden, loaded: its meta and its runs as the check's input (no
/// reference; `apply_oracle` done).
#[derive(Clone, Debug)]
pub struct Golden {
    pub meta: Meta,
    pub input: CheckInput,
}

/// The seed of the golden runs of a spec of seed `seed`: another stream,
/// so that the golden and the check's runs of the same spec are
/// independent.
pub fn golden_seed(seed: u64) -> u64 {
    hash_key(&[seed, hash_str("golden")])
}

/// The spec `golden save` runs: `spec` named `<name>-golden`, with
/// [`golden_seed`].
pub fn golden_spec(spec: &Spec) -> Spec {
    let mut g = spec.clone();
    g.name = format!("{}-golden", spec.name);
    g.seed = golden_seed(spec.seed);
    g
}

fn image_path(dir: &Path, rel: &str) -> PathBuf {
    dir.join(rel)
}

fn estimator_rel(name: &str, what: &str) -> String {
    format!("estimators/{}/{what}.exr", slug(name))
}

fn strategy_rel(i: i32, j: i32, what: &str) -> String {
    format!(
        "pyramid/{}/{what}.exr",
        crate::transport::Strategy::new(i, j)
    )
}

impl Golden {
    /// From a check input in memory (the calibration tests); `key`,
    /// `build` and `seed` are recorded as given.
    pub fn from_input(input: &CheckInput, key: Key, build: Build, seed: u64) -> Golden {
        let mut input = input.clone();
        input.reference = None;
        input.notes.clear();
        for e in &mut input.estimators {
            e.max_sample = None;
            e.nonfinite = 0;
        }
        for s in &mut input.pyramid {
            s.weighted = None;
        }
        let meta = Meta {
            format: GOLDEN_FORMAT,
            key,
            build,
            experiment: input.experiment.clone(),
            runs: input.runs,
            spp: input.spp,
            seed,
            estimators: input.estimators.iter().map(|e| e.name.clone()).collect(),
            strategies: input.pyramid.iter().map(|s| (s.i, s.j)).collect(),
            oracle: input.pyramid.iter().all(|s| s.second_moment.is_some()),
        };
        Golden { meta, input }
    }

    /// Saves the runs of a results store as a golden into `out` (created;
    /// an existing folder must be a golden, whose images are replaced).
    pub fn save(results: &Results, out: &Path) -> Result<Golden> {
        if out.exists() && !out.join("golden.json").exists() {
            let empty = std::fs::read_dir(out).map_or(true, |mut d| d.next().is_none());
            if !empty {
                bail!(
                    "{} exists and is not a golden folder (no golden.json): refusing to write into it",
                    out.display()
                );
            }
        }
        for sub in ["estimators", "pyramid"] {
            let d = out.join(sub);
            if d.exists() {
                std::fs::remove_dir_all(&d)
                    .with_context(|| format!("cannot clear {}", d.display()))?;
            }
        }
        let s = &results.summary;
        let mut input = CheckInput::load(results)?;
        input.notes.clear();
        let key = Key::of_store(results)?;
        let golden = Golden::from_input(&input, key, Build::current(), s.seed);
        let put = |rel: &str, img: &Image| -> Result<()> {
            let p = image_path(out, rel);
            std::fs::create_dir_all(p.parent().expect("has a folder"))
                .with_context(|| format!("cannot create the folder of {}", p.display()))?;
            write_exr(&p, img)
        };
        for e in &s.estimators {
            for what in ["mean", "variance"] {
                put(
                    &estimator_rel(&e.name, what),
                    &results.estimator_image(&e.name, what)?,
                )?;
            }
        }
        if let Some(p) = &s.pyramid {
            for st in &p.strategies {
                for (what, file) in [
                    ("mean", "mean"),
                    ("variance", "variance"),
                    ("second_moment", "second_moment"),
                ] {
                    match results.pyramid_image(&st.name, "unweighted", file) {
                        Ok(img) => put(&strategy_rel(st.i, st.j, what), &img)?,
                        Err(e) if what == "second_moment" => drop(e),
                        Err(e) => return Err(e),
                    }
                }
            }
        }
        let text = serde_json::to_string_pretty(&golden.meta)?;
        crate::image::write_bytes_atomically(&out.join("golden.json"), text.as_bytes())?;
        Golden::load(out)
    }

    /// Reads a golden folder; errors name the file.
    pub fn load(dir: &Path) -> Result<Golden> {
        let path = dir.join("golden.json");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "cannot read {} (is this a golden folder? `mislab golden save SPEC --out DIR` writes one)",
                path.display()
            )
        })?;
        let meta: Meta = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}:{}:{}: corrupt golden: {e}",
                path.display(),
                e.line(),
                e.column()
            )
        })?;
        if meta.format != GOLDEN_FORMAT {
            bail!(
                "{}: golden format {}, this mislab reads {GOLDEN_FORMAT}: save the golden again",
                path.display(),
                meta.format
            );
        }
        let k = &meta.key;
        let read = |rel: &str| -> Result<Image> {
            let p = image_path(dir, rel);
            let img =
                read_exr(&p).with_context(|| format!("reading golden image {}", p.display()))?;
            if (img.width, img.height) != (k.width, k.height) {
                bail!(
                    "{}: {}x{} image in a {}x{} golden",
                    p.display(),
                    img.width,
                    img.height,
                    k.width,
                    k.height
                );
            }
            Ok(img)
        };
        let mut estimators = Vec::new();
        for name in &meta.estimators {
            let mean = read(&estimator_rel(name, "mean"))?;
            let var = read(&estimator_rel(name, "variance"))?;
            estimators.push(EstimatorData {
                name: name.clone(),
                estimate: Estimate::from_runs(mean, &var, meta.runs),
                max_sample: None,
                nonfinite: 0,
            });
        }
        let mut pyramid = Vec::new();
        for &(i, j) in &meta.strategies {
            let mean = read(&strategy_rel(i, j, "mean"))?;
            let var = read(&strategy_rel(i, j, "variance"))?;
            let second_moment = if meta.oracle {
                Some(read(&strategy_rel(i, j, "second_moment"))?)
            } else {
                None
            };
            pyramid.push(StrategyData {
                i,
                j,
                unweighted: Estimate::from_runs(mean, &var, meta.runs),
                weighted: None,
                second_moment,
            });
        }
        let mut input = CheckInput {
            experiment: meta.experiment.clone(),
            scene: k.scene.clone(),
            width: k.width,
            height: k.height,
            max_vertices: k.max_vertices,
            runs: meta.runs,
            spp: meta.spp,
            pinhole: k.pinhole,
            reference: None,
            estimators,
            pyramid,
            has_delta: Some(k.has_delta),
            // only the reference tests ask, and a golden check has no reference
            delta_lights: false,
            furnace: k.furnace,
            run_blocks: None,
            notes: Vec::new(),
            classes: Vec::new(),
        };
        input.apply_oracle();
        input.notes.clear();
        Ok(Golden { meta, input })
    }

    /// One line on where the golden came from.
    pub fn describe(&self, dir: &Path) -> String {
        let b = &self.meta.build;
        let commit = match (&b.git_commit, b.git_dirty) {
            (Some(c), Some(true)) => format!("commit {} (with uncommitted changes)", short(c)),
            (Some(c), _) => format!("commit {}", short(c)),
            (None, _) => "no git commit".into(),
        };
        format!(
            "golden {}: mislab {} ({commit}), saved {}, {} runs × {} spp",
            dir.display(),
            b.mislab_version,
            b.date,
            self.meta.runs,
            self.meta.spp
        )
    }
}

fn short(commit: &str) -> &str {
    &commit[..commit.len().min(12)]
}

/// The golden test: every estimator and every pyramid strategy `C[i,j]`
/// (unweighted) that both sides have, current against golden, by
/// `suite::compare` (image and blocks, CLT guard on both sides). Returns
/// notes on what only one side has.
pub(super) fn against_golden(
    tally: &mut Tally,
    current: &CheckInput,
    golden: &Golden,
    tiles: &[Block],
    whole: &Block,
) -> Vec<String> {
    let g = &golden.input;
    let mut only = Vec::new();
    for e in &current.estimators {
        match g.estimators.iter().find(|x| x.name == e.name) {
            Some(ge) => compare(
                tally,
                Test::Golden,
                &e.name,
                "vs golden",
                &e.estimate,
                &ge.estimate,
                tiles,
                whole,
                &[],
            ),
            None => only.push(format!("{} (current only)", e.name)),
        }
    }
    for ge in &g.estimators {
        if !current.estimators.iter().any(|e| e.name == ge.name) {
            only.push(format!("{} (golden only)", ge.name));
        }
    }
    for s in &current.pyramid {
        match g.pyramid.iter().find(|x| (x.i, x.j) == (s.i, s.j)) {
            Some(gs) => compare(
                tally,
                Test::Golden,
                &s.name(),
                "vs golden",
                &s.unweighted,
                &gs.unweighted,
                tiles,
                whole,
                &[],
            ),
            None => only.push(format!("{} (current only)", s.name())),
        }
    }
    for gs in &g.pyramid {
        if !current.pyramid.iter().any(|s| (s.i, s.j) == (gs.i, gs.j)) {
            only.push(format!("{} (golden only)", gs.name()));
        }
    }
    if only.is_empty() {
        Vec::new()
    } else {
        vec![format!("golden test skips {}", only.join(", "))]
    }
}

/// All tests of `check` on `input`, plus the golden test against `golden`
/// (whose key the caller has matched: [`check_dir`]).
pub fn check(input: &CheckInput, config: &CheckConfig, golden: &Golden) -> Report {
    super::check_with(input, config, Some(golden))
}

/// The p-values of all tests including the golden one (calibration studies).
pub fn units(input: &CheckInput, config: &CheckConfig, golden: &Golden) -> Vec<super::Unit> {
    super::units_and_left_out(input, config, Some(golden)).0
}

/// Loads a results folder and the golden in `golden_dir`, refuses a
/// mismatch of key (naming every differing field) or a store rendered
/// with the golden's own seed, checks and writes `<dir>/check.json`.
pub fn check_dir(dir: &Path, config: &CheckConfig, golden_dir: &Path) -> Result<Report> {
    let golden = Golden::load(golden_dir)?;
    let results = Results::load(dir)?;
    let key = Key::of_store(&results)?;
    let diff = golden.meta.key.differences(&key);
    if !diff.is_empty() {
        bail!(
            "{} does not match the golden {} (scene or settings differ): {}",
            dir.display(),
            golden_dir.display(),
            diff.join("; ")
        );
    }
    if results.summary.seed == golden.meta.seed {
        bail!(
            "{} was rendered with the golden's own seed {}: its runs are the golden's samples, not independent ones; check a store of another seed (the spec's own: `golden save` renders with a derived seed)",
            dir.display(),
            golden.meta.seed
        );
    }
    let input = CheckInput::load(&results)?;
    let mut report = check(&input, config, &golden);
    report.notes.insert(0, golden.describe(golden_dir));
    report.write(&dir.join("check.json"))?;
    Ok(report)
}
