//! What `check` reads: the estimates of a results store (results/README.md),
//! independent of the files, so that tests can also build them in memory.

use anyhow::Result;

use super::paired::RunBlocks;
use super::welch::Estimate;
use crate::experiment::Results;
use crate::image::Image;
use crate::transport::{Estimator, Strategy};

/// One estimator of the experiment.
#[derive(Clone, Debug)]
pub struct EstimatorData {
    pub name: String,
    pub estimate: Estimate,
    /// Largest single-run value per pixel (test 4), if stored.
    pub max_sample: Option<Image>,
    pub nonfinite: u64,
}

/// One strategy `C[i,j]` of the pyramid pass.
#[derive(Clone, Debug)]
pub struct StrategyData {
    pub i: i32,
    pub j: i32,
    pub unweighted: Estimate,
    /// Weighted by the pyramid's estimator, if stored.
    pub weighted: Option<Estimate>,
    /// The variance oracle M_p (`unweighted/second_moment.exr`), if stored.
    pub second_moment: Option<Image>,
}

impl StrategyData {
    pub fn name(&self) -> String {
        Strategy::new(self.i, self.j).to_string()
    }
    /// Number of path vertices n = i + j + 2.
    pub fn n(&self) -> u32 {
        Strategy::new(self.i, self.j).n() as u32
    }
}

/// The closed form of a furnace (recorded in the store's scene facts).
pub use crate::scene::Furnace;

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
    /// different paths)? None when unknown.
    pub has_delta: Option<bool>,
    /// Does the scene have point/spot lights (the strategies C[-1,j]
    /// then miss the paths from them)?
    pub delta_lights: bool,
    /// The closed form, when the scene has one (the furnace).
    pub furnace: Option<Furnace>,
    /// Per-run block means of the pyramid strategies (the paired test 2),
    /// when the store has them (`run_blocks.bin`).
    pub run_blocks: Option<RunBlocks>,
    /// Things the reader should know (skipped parts).
    pub notes: Vec<String>,
    /// The path classes of the store (test 5), empty without.
    pub classes: Vec<ClassData>,
}

/// One path class of the store: its expression, the reference's class
/// image and every estimator's (in the order of `CheckInput::estimators`).
#[derive(Clone, Debug)]
pub struct ClassData {
    pub expression: String,
    pub reference: Estimate,
    pub estimators: Vec<(String, Estimate)>,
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
                Estimator::Strategy(st) => st.n() as u32 == n && !(pinhole && st.j() == -1),
                Estimator::Combined(_) => true,
                _ => !(pinhole && e.chosen(n as usize).is_some_and(|st| st.j() == -1)),
            })
            .collect(),
    )
}

/// The estimator named `name` if it uses one strategy per path length
/// (`pt`, `nee`, a family, a lone C[i,j]); None for combinations and
/// names that do not parse.
fn single_technique(name: &str) -> Option<Estimator> {
    Estimator::parse(name).ok().filter(|e| e.rule().is_none())
}

/// Does `estimator` cover every path (so that it estimates the same image
/// as the reference)? Uses the estimator's own coverage rules.
pub fn covers_everything(
    estimator: &str,
    pinhole: bool,
    has_delta: bool,
    delta_lights: bool,
    max_vertices: u32,
) -> bool {
    match Estimator::parse(estimator) {
        Ok(e) => e
            .coverage_notes(pinhole, has_delta, delta_lights, max_vertices)
            .is_empty(),
        Err(_) => false,
    }
}

/// `run_blocks.bin` of a store with `strategies` pyramid
/// strategies, None (with a note) when it is missing or does not fit.
fn load_run_blocks(
    results: &Results,
    strategies: usize,
    notes: &mut Vec<String>,
) -> Option<RunBlocks> {
    let path = results.dir.join("run_blocks.bin");
    let s = &results.summary;
    let read = std::fs::read(&path)
        .map_err(anyhow::Error::from)
        .and_then(|b| RunBlocks::from_bytes(&b));
    match read {
        Ok(rb)
            if (rb.width, rb.height, rb.strategies, rb.runs)
                == (s.width, s.height, strategies, s.runs) =>
        {
            Some(rb)
        }
        Ok(_) => {
            notes.push(format!(
                "{} does not match the store's size: test 2 uses unpaired Welch tests",
                path.display()
            ));
            None
        }
        Err(e) => {
            notes.push(format!(
                "no per-run block means ({}: {e:#}; an older store): test 2 uses unpaired Welch tests",
                path.display()
            ));
            None
        }
    }
}

/// The CLT guard's variance oracle of a class image in test 5 (README
/// "Path classes"): the reference's variance of its class mean V* (over
/// N_ref = `reference_spp` samples per pixel) scaled to the runs' R·spp
/// samples, V* · N_ref / (R · spp), the variance a run mean would have
/// with the reference's per-sample variance. The reference has N_ref /
/// (R·spp) times more samples (16× in `mirror-caustic.json`), so it has
/// seen the rare large contributions of a sparse class that 16 runs can
/// all miss: then the runs show a low mean AND a low variance (measured:
/// `power:2 · other` on mirror-caustic, one 6×6 block whose first 16
/// runs had a standard deviation 3× below that of 128 runs, t = −5.1,
/// while the 128 runs' mean agrees with the reference, t = −0.08). The
/// guard then judges max(runs' variance, this), so such a block is left
/// out rather than failed. An estimator better than the reference in a
/// class is judged by the reference's larger variance: fewer of its
/// blocks are tested (conservative, never a false failure). The
/// t-statistic keeps the runs' own variance, as with the pyramid oracle.
pub fn class_oracle(reference_var_mean: &Image, reference_spp: u32, runs: u32, spp: u32) -> Image {
    let scale = reference_spp.max(1) as f32 / (runs.max(1) as f32 * spp.max(1) as f32);
    Image {
        width: reference_var_mean.width,
        height: reference_var_mean.height,
        data: reference_var_mean
            .data
            .iter()
            .map(|v| [v[0] * scale, v[1] * scale, v[2] * scale])
            .collect(),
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
                    oracle_var: None,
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
                let second_moment = results
                    .pyramid_image(&st.name, "unweighted", "second_moment")
                    .ok();
                pyramid.push(StrategyData {
                    i: st.i,
                    j: st.j,
                    unweighted: Estimate::from_runs(mean, &var, s.runs),
                    weighted,
                    second_moment,
                });
            }
        }
        let run_blocks = if pyramid.is_empty() {
            None
        } else {
            load_run_blocks(results, pyramid.len(), &mut notes)
        };
        let mut classes = Vec::new();
        for c in &s.path_classes {
            let img = |rel: String| results.image(&format!("{}/{rel}", c.dir));
            let reference = Estimate {
                mean: img("reference/mean.exr".into())?,
                var_mean: img("reference/variance.exr".into())?,
                dof: s.reference.batches.saturating_sub(1) as f64,
                oracle_var: None,
            };
            let oracle = class_oracle(&reference.var_mean, s.reference.spp, s.runs, s.spp);
            let mut ests = Vec::new();
            for e in &c.estimators {
                let d = format!("estimators/{}", crate::experiment::results::slug(&e.name));
                let mean = img(format!("{d}/mean.exr"))?;
                let var = img(format!("{d}/variance.exr"))?;
                let mut est = Estimate::from_runs(mean, &var, s.runs);
                est.oracle_var = Some(oracle.clone());
                ests.push((e.name.clone(), est));
            }
            classes.push(ClassData {
                expression: c.expression.clone(),
                reference,
                estimators: ests,
            });
        }
        let mut input = CheckInput {
            classes,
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
            has_delta: Some(s.scene_facts.has_delta),
            delta_lights: s.scene_facts.delta_lights,
            furnace: s.scene_facts.analytic,
            run_blocks,
            notes,
        };
        input.apply_oracle();
        input.raise_class_oracles();
        Ok(input)
    }

    /// Test 5's guard also judges an estimator's class image by the
    /// estimator's own variance oracle of the whole image (`apply_oracle`:
    /// single-technique estimators with a pyramid), the larger per pixel
    /// channel of it and `class_oracle`. Not a bound on the class's own
    /// variance but a proxy that is large exactly where the estimator
    /// misses a rare mode of the pixel: measured on veach-mis, `nee · L D
    /// E` failed one 8×8 block (t = −6.59) whose whole-image test 1 unit
    /// the pyramid oracle had left out. Only the guard uses it: tests are
    /// dropped, never made to fail.
    pub fn raise_class_oracles(&mut self) {
        for c in self.classes.iter_mut() {
            for (name, e) in c.estimators.iter_mut() {
                let Some(whole) = self
                    .estimators
                    .iter()
                    .find(|d| &d.name == name)
                    .and_then(|d| d.estimate.oracle_var.as_ref())
                else {
                    continue;
                };
                match e.oracle_var.as_mut() {
                    None => e.oracle_var = Some(whole.clone()),
                    Some(o) => {
                        for (a, b) in o.data.iter_mut().zip(&whole.data) {
                            for k in 0..3 {
                                a[k] = a[k].max(b[k]);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The variance oracle (module doc of `check`): sets
    /// `Estimate::oracle_var` of every single strategy of the pyramid to
    /// the variance of its mean that its balance-mixture second moment
    /// implies, and that of every single-technique estimator to the sum of
    /// its strategies'. The CLT guard judges a comparison by the larger of
    /// that and the runs' variance. Per pixel and channel, one pass of
    /// `C[i,j]` has variance M − I² (M − I²/(W·H) for the light-side
    /// strategies j ≤ 0, whose W·H light subpaths per pass are
    /// independent), and the mean of R runs of spp passes that over R·spp. A single-technique estimator adds the variances of its
    /// strategy of each length (the covariance between lengths, which the
    /// runs' variance includes, is left out). Adds a note saying how often
    /// the oracle exceeds the runs' variance more than twofold.
    ///
    /// Why only the guard and not the t-statistic: where the runs have seen
    /// the tail, the self-normalized t (the runs' own variance) is the
    /// better-calibrated statistic, also for the infinite-variance
    /// connections near the Cornell box's edges, where a t with the true
    /// (huge) variance is far too conservative (tests/it/check/ measures
    /// the calibration); where the runs missed a rare mode, the oracle
    /// shows a relative standard error that the guard refuses.
    pub fn apply_oracle(&mut self) {
        if self.pyramid.is_empty() {
            if self
                .estimators
                .iter()
                .any(|e| single_technique(&e.name).is_some())
            {
                self.notes.push(
                    "no variance oracle (the experiment has no pyramid): the CLT guard judges single-technique estimators by their runs' variance alone, which misses rare paths no run found".into(),
                );
            }
            return;
        }
        if self.pyramid.iter().any(|s| s.second_moment.is_none()) {
            self.notes.push(
                "no variance oracle in the store (written by an older mislab): single strategies are tested with the variance of their runs alone".into(),
            );
            return;
        }
        let passes = (self.runs.max(1) as f64) * (self.spp.max(1) as f64);
        let lights = (self.width as f64 * self.height as f64).max(1.0);
        // The oracle's variance of the mean, per strategy.
        let oracle: Vec<Vec<[f64; 3]>> = self
            .pyramid
            .iter()
            .map(|s| {
                let m2 = s.second_moment.as_ref().expect("checked above");
                let c = if s.j >= 1 { 1.0 } else { 1.0 / lights };
                (m2.data.iter().zip(&s.unweighted.mean.data))
                    .map(|(m, i)| {
                        std::array::from_fn(|k| {
                            let i = i[k] as f64;
                            (m[k] as f64 - c * i * i).max(0.0) / passes
                        })
                    })
                    .collect()
            })
            .collect();
        let (mut raised, mut total) = (0usize, 0usize);
        let (w, h) = (self.width, self.height);
        let mut set_oracle = |e: &mut Estimate, v: &[[f64; 3]]| {
            let mut img = Image::new(w, h);
            for ((o, px), run) in img.data.iter_mut().zip(v).zip(&e.var_mean.data) {
                for k in 0..3 {
                    o[k] = px[k] as f32;
                    total += 1;
                    if o[k] > 2.0 * run[k] {
                        raised += 1;
                    }
                }
            }
            e.oracle_var = Some(img);
        };
        for (s, v) in self.pyramid.iter_mut().zip(&oracle) {
            set_oracle(&mut s.unweighted, v);
        }
        let index = |i: i32, j: i32| self.pyramid.iter().position(|s| (s.i, s.j) == (i, j));
        for e in self.estimators.iter_mut() {
            let Some(est) = single_technique(&e.name) else {
                continue;
            };
            let mut sum = vec![[0.0f64; 3]; e.estimate.var_mean.data.len()];
            for n in 2..=self.max_vertices {
                let Some(st) = est.chosen(n as usize) else {
                    continue;
                };
                if let Some(k) = index(st.i(), st.j()) {
                    for (a, b) in sum.iter_mut().zip(&oracle[k]) {
                        for c in 0..3 {
                            a[c] += b[c];
                        }
                    }
                }
            }
            set_oracle(&mut e.estimate, &sum);
        }
        self.notes.push(format!(
            "variance oracle: more than twice the runs' variance in {:.2}% of the pixel-channels of single strategies and single-technique estimators",
            100.0 * raised as f64 / total.max(1) as f64
        ));
    }
}
