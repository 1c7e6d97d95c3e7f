//! `check`: statistical unbiasedness checks of a results store,
//! the regression gate of the renderer. Four tests:
//!
//! 1. **Against the reference.** For every estimator that covers every
//!    path, per colour channel, the run mean m against the reference mean
//!    I* by Welch's two-sample t-test: t = (m − I*) / √(s²/R + V*), with
//!    the Welch–Satterthwaite degrees of freedom (R − 1 for the runs,
//!    B − 1 for the reference's batches), p from Student's t (statrs).
//!    Done for the whole image (powerful against a small bias spread over
//!    many pixels: a strategy scaled by 1.02) and for every k×k block
//!    (localized biases). Blocks, not pixels, because the t-test needs the
//!    central limit theorem in the far tail that a multiple-comparison
//!    level reaches; k is chosen so that a block holds at least
//!    `CheckConfig::min_block_samples` samples (R·spp·k²), or set
//!    explicitly (k = 1 is per pixel).
//! 2. **Strategies against each other, no reference.** For every path
//!    length n, every strategy `C[i,j]` that produces paths of that length
//!    (non-zero unweighted pyramid image), and the sum of the weighted
//!    images of that length (which equals them iff the MIS weights of
//!    every path sum to one), pairwise Welch tests per image and per block.
//!    Skipped when the scene has delta materials (strategies then cover
//!    different path sets) or when the store has no pyramid.
//! 3. **Against the closed form.** On a scene with an analytic answer
//!    (the built-in `furnace`, recorded in the store's scene facts), every
//!    strategy and every per-length weighted sum against Le·a^(n−2), every
//!    estimator and the reference against Σ_{n covered} Le·a^(n−2) (the
//!    truncation of Le/(1−a) at max_vertices), the expectation known
//!    exactly (zero variance).
//! 4. **Variance sanity.** Per estimator, the largest fraction of a
//!    pixel's R-run sum held by one run (from `max_sample.exr`): a warning
//!    figure for heavy tails that a finite-looking variance hides, not a
//!    failure. A NaN/Inf contribution dropped by the renderer fails.
//! 5. **Path classes against the reference's.** With path classes in the
//!    store (README "Path classes"), every class image of every estimator
//!    that test 1 tests, against the reference's image of that class,
//!    exactly as test 1 (Welch per image and per block, the same CLT
//!    guard, which leaves out more here: class images are sparse). The
//!    guard judges a class image by the larger of its runs' variance and
//!    two oracles: the reference's class variance scaled to the runs'
//!    samples (`data::class_oracle`: 16 runs can all miss a sparse
//!    class's rare large contributions that the reference's N_ref samples
//!    have seen) and, for a single-technique estimator, its whole-image
//!    oracle (`CheckInput::raise_class_oracles`). Rows
//!    are named "estimator · class"; the groups (5, image) and (5, block)
//!    take their share of α like the others.
//!
//! **What a mislab reference cannot reveal.** The reference of test 1 is
//! rendered by mislab itself, so a bias that every estimator shares (a
//! wrong BSDF, a wrong light pdf used everywhere, a wrong camera
//! importance) is in the reference too and test 1 passes. Tests 2 and 3
//! do not depend on a mislab reference: strategies with different
//! sampling densities agree only if each is correct, and the furnace
//! answer is analytic; an independent reference (Tungsten's images of the
//! pbrt scenes) closes the rest of the gap.
//!
//! **Variances.** Block variances sum the per-pixel variances, i.e.
//! assume pixels independent: exact for estimators whose contributions
//! stay in their pixel and for single strategies (a light subpath splats
//! one contribution per strategy; the fixed number of light subpaths
//! makes pixel counts slightly negatively correlated, a conservative
//! error); for combinations that splat several vertices of one light path
//! into one block the covariance is second order for sparse splats. Sums
//! of weighted strategy images use the Cauchy–Schwarz bound (Σ sd)². The
//! false-positive rate of the whole machinery is measured in
//! tests/it/check/.
//!
//! **CLT guard and variance oracle.** A comparison is made only where
//! each side's relative standard error is at most `max_rel_se` (the
//! t-test needs the central limit theorem far in its tail); the others
//! are counted and reported as left out. A strategy that rarely finds the
//! paths carrying a block's value (light sampling on Veach's sharpest
//! plate reflecting the largest light: about one hit in 6 000 samples)
//! has, in most runs, seen none of them: a low mean with a low variance,
//! so the runs' own standard error looks small and Welch's t calls the
//! strategy biased (without the oracle, t = −90 for `nee` on `veach-mis`).
//! The pyramid pass therefore also accumulates, for every strategy C_m,
//! the balance heuristic's estimate of its second moment ∫ f²/p_m from
//! the samples of all strategies (`bdpt::oracle_terms`;
//! `pyramid/<C>/unweighted/second_moment.exr`), which sees those paths
//! through the strategies that sample them well; tests/it/oracle.rs checks
//! that it equals each strategy's own second moment where all sample
//! well. The guard judges the larger of the runs' variance and the
//! oracle's (for a single-technique estimator, the sum over its
//! strategies of each length). The t-statistic itself keeps the runs'
//! variance (self-normalized, better calibrated where the runs have seen
//! the tail). So a heavy-tailed estimator is not declared unbiased
//! either: where its variance is too large for this many samples, it is
//! not tested, and the note says how much was left out.
//!
//! **Pass rule.** The p-values form groups: (test, scope) with scope
//! "image" or "block". The level α (default 0.01) is split equally among
//! the G non-empty groups (Bonferroni) and within a group of m p-values
//! Šidák's level 1 − (1 − α/G)^(1/m) applies. `check` fails when any
//! p-value falls below its group's level, or when an estimator dropped
//! NaN/Inf contributions. The family-wise error rate over everything a
//! check tests is then at most α (Šidák's inequality holds for two-sided
//! tests of positively dependent normal statistics). Why this rule and
//! not Mitsuba 3's "99.75 % of pixels pass": a tolerance for failing
//! pixels would hide exactly the localized biases the block tests are
//! for, and the image-level tests, which carry the power against small
//! global biases, get a share of α of their own instead of being diluted
//! by thousands of block tests. The reported p-value of a row is its
//! smallest p adjusted for its family: min(1, G·(1 − (1 − p)^m)); the row
//! fails iff that is below α.

pub mod data;
mod detect;
pub mod golden;
pub mod paired;
pub mod power;
pub mod regression;
pub mod report;
pub mod suite;
pub mod welch;

use serde::{Deserialize, Serialize};

pub use data::{CheckInput, EstimatorData, Furnace, StrategyData};
pub use detect::percent as power_percent;
pub use report::{Detectable, Report, Row, Status};
use welch::{Block, TTest};

/// Default family-wise significance level.
pub const DEFAULT_ALPHA: f64 = 0.01;

/// Default minimum number of samples (R·spp·k²) per block.
pub const DEFAULT_MIN_BLOCK_SAMPLES: u64 = 4096;

/// Default CLT guard (≈ 100 effective non-zero samples).
pub const DEFAULT_MAX_REL_SE: f64 = 0.03;

/// How to check.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckConfig {
    /// Family-wise significance level.
    pub alpha: f64,
    /// Block side k; None: the smallest k with R·spp·k² ≥
    /// `min_block_samples` (at most half the shorter image side).
    pub block: Option<u32>,
    pub min_block_samples: u64,
    /// CLT guard: a side with an estimated variance is compared only when
    /// its relative standard error is at most this (suite::clt_ok).
    pub max_rel_se: f64,
    /// A strategy or estimator whose smallest detectable bias (`power`,
    /// relative, at power 0.8) exceeds this is reported "not tested".
    pub max_mdb: f64,
    /// Test 2 as paired tests of every strategy against the weighted sum
    /// of its length, where the store has per-run block means
    /// (`paired`); false: the unpaired Welch tests with the
    /// Cauchy–Schwarz bound (kept to measure the power gained).
    pub paired: bool,
}

impl Default for CheckConfig {
    fn default() -> Self {
        CheckConfig {
            alpha: DEFAULT_ALPHA,
            block: None,
            min_block_samples: DEFAULT_MIN_BLOCK_SAMPLES,
            max_rel_se: DEFAULT_MAX_REL_SE,
            max_mdb: power::DEFAULT_MAX_MDB,
            paired: true,
        }
    }
}

impl CheckConfig {
    /// The block side for an experiment of `runs` × `spp` samples per pixel.
    pub fn block_side(&self, runs: u32, spp: u32, width: u32, height: u32) -> u32 {
        if let Some(k) = self.block {
            return k.max(1);
        }
        let per_pixel = (runs as u64 * spp as u64).max(1);
        let mut k = 1u32;
        while per_pixel * (k as u64 * k as u64) < self.min_block_samples {
            k += 1;
        }
        k.min((width.min(height) / 2).max(1))
    }
}

/// Which test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Test {
    /// Test 1: estimator vs reference.
    Reference,
    /// Test 2: strategies of one length vs each other.
    Agreement,
    /// Test 3: furnace closed form.
    Furnace,
    /// Current runs against a trusted build's runs (`golden`).
    Golden,
    /// Test 5: each path class of an estimator vs the reference's class.
    Class,
}

impl Test {
    pub fn label(&self) -> &'static str {
        match self {
            Test::Reference => "1 reference",
            Test::Agreement => "2 strategies",
            Test::Furnace => "3 furnace",
            Test::Golden => "golden",
            Test::Class => "5 path classes",
        }
    }
}

/// Whole image or one block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Scope {
    Image,
    Block,
}

/// One p-value: a channel of one block (or of the image) of one comparison.
#[derive(Clone, Debug)]
pub struct Unit {
    pub test: Test,
    pub scope: Scope,
    /// The row it belongs to (estimator, strategy, or path length).
    pub subject: String,
    /// What exactly was compared, when the subject has several comparisons.
    pub label: String,
    pub block: Block,
    pub channel: usize,
    /// Mean of the second (reference, expected) side.
    pub expected: f64,
    pub result: TTest,
}

/// The p-values of tests 1–3 (for calibration studies), the block side,
/// and notes on what was skipped.
pub fn units(input: &CheckInput, config: &CheckConfig) -> (Vec<Unit>, u32, Vec<String>) {
    let (units, k, notes, _) = units_and_left_out(input, config, None);
    (units, k, notes)
}

/// A pixel-channel comparison the CLT guard left out: test, scope,
/// subject and block.
pub(crate) type LeftOutUnit = (Test, Scope, String, welch::Block);

/// [`units`] (with the golden test when `golden` is given) and the
/// comparisons the CLT guard left out.
fn units_and_left_out(
    input: &CheckInput,
    config: &CheckConfig,
    golden: Option<&golden::Golden>,
) -> (Vec<Unit>, u32, Vec<String>, Vec<LeftOutUnit>) {
    let k = config.block_side(input.runs, input.spp, input.width, input.height);
    let (tiles, whole) = suite::layout(input, k);
    let mut units = Vec::new();
    let mut untestable = Vec::new();
    let mut notes = input.notes.clone();
    for e in &input.estimators {
        if let Some(why) = crate::transport::pilot::biased_by_construction(&e.name) {
            notes.push(format!("{}: {why}", e.name));
        }
    }
    let mut tally = suite::Tally {
        units: &mut units,
        untestable: &mut untestable,
        max_rel_se: config.max_rel_se,
    };
    let paired = config.paired.then_some(input.run_blocks.as_ref()).flatten();
    let skipped = suite::against_reference(&mut tally, input, &tiles, &whole);
    for (e, why) in skipped {
        notes.push(format!("test 1 skips {e}: {why}"));
    }
    if input.reference.is_none() {
        notes.push("no reference: test 1 skipped".into());
    }
    if let Some(w) = suite::strategies_agree(&mut tally, input, &tiles, &whole, paired) {
        notes.push(format!("test 2 skipped: {w}"));
    }
    if let Some(rb) = paired.filter(|rb| rb.block != k) {
        notes.push(format!(
            "test 2 unpaired: the store's per-run block means are of {0}x{0} blocks, this check uses {k}x{k}",
            rb.block
        ));
    }
    suite::furnace(&mut tally, input, &tiles, &whole);
    if let Some(g) = golden {
        notes.extend(golden::against_golden(&mut tally, input, g, &tiles, &whole));
    }
    suite::classes_against_reference(&mut tally, input, &tiles, &whole);
    if !untestable.is_empty() {
        let mut groups: std::collections::BTreeMap<(Test, Scope), (usize, usize)> =
            Default::default();
        for (t, s, ..) in &untestable {
            groups.entry((*t, *s)).or_default().0 += 1;
        }
        for u in &units {
            groups.entry((u.test, u.scope)).or_default().1 += 1;
        }
        let parts: Vec<String> = groups
            .iter()
            .map(|((t, s), (out, tested))| {
                let scope = if *s == Scope::Image {
                    "image"
                } else {
                    "blocks"
                };
                format!("test {} {scope} {out} of {}", t.label(), out + tested)
            })
            .collect();
        notes.push(format!(
            "comparisons (pixel-channel units) left out by the CLT guard (relative standard error > {}): {}",
            config.max_rel_se,
            parts.join(", ")
        ));
    }
    (units, k, notes, untestable)
}

/// Runs the four tests on `input`.
pub fn check(input: &CheckInput, config: &CheckConfig) -> Report {
    check_with(input, config, None)
}

/// [`check`], with the golden test when `golden` is given.
fn check_with(input: &CheckInput, config: &CheckConfig, golden: Option<&golden::Golden>) -> Report {
    let (units, k, notes, left_out) = units_and_left_out(input, config, golden);
    let tails = suite::tails(input);
    report::build(input, config, k, units, tails, notes, &left_out)
}

/// Loads a results folder, checks it and writes `<dir>/check.json`.
pub fn check_dir(dir: &std::path::Path, config: &CheckConfig) -> anyhow::Result<Report> {
    let results = crate::experiment::Results::load(dir)?;
    let input = CheckInput::load(&results)?;
    let report = check(&input, config);
    report.write(&dir.join("check.json"))?;
    Ok(report)
}
