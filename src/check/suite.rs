//! The four tests of `check`, each producing test units (one p-value per
//! channel of the whole image or of one block) or, for test 4, figures
//! (in `tails`).

mod tails;

pub use tails::{tails, TailFigure, DOMINATED_WARN, FRACTION_WARN};

use super::data::{covered_lengths, covers_everything, CheckInput};
use super::welch::{block_moment, block_var, blocks, welch, Block, Estimate, Moment};
use super::{Scope, Test, Unit};

/// The guard of the central limit theorem: a side whose variance is
/// estimated (dof > 0) is usable only when its relative standard error
/// √V/|m| is at most `max_rel_se`. For a mean of N samples that are
/// mostly zero with rare hits (a strategy that seldom finds the light),
/// √V/m ≈ 1/√(expected hits), so 0.1 asks for ≈ 100 effective non-zero
/// samples; below that the mean and the variance estimate are strongly
/// correlated (few hits: low mean AND low variance) and t has far heavier
/// tails than Student's. A side with m = 0 and V = 0 from runs (nothing
/// seen) is not usable either: rare and absent cannot be told apart.
/// Where the store has a variance oracle (`oracle`, the block variance of
/// the mean it implies), the larger of the two variances is judged: the
/// runs of a strategy that missed a rare mode show a small variance, the
/// oracle, estimated from every strategy's samples, does not.
pub(super) fn clt_ok(m: &Moment, oracle: Option<f64>, dof: f64, max_rel_se: f64) -> bool {
    let var = m.var.max(oracle.unwrap_or(0.0));
    dof <= 0.0 || (m.mean != 0.0 && var.sqrt() <= max_rel_se * m.mean.abs())
}

/// Where comparisons go: the p-values made, and the comparisons the CLT
/// guard left out.
pub struct Tally<'a> {
    pub units: &'a mut Vec<Unit>,
    /// Comparisons left out by the CLT guard: test, scope, subject and
    /// block of each left-out pixel-channel unit.
    pub untestable: &'a mut Vec<(Test, Scope, String, Block)>,
    pub max_rel_se: f64,
}

/// Compares two estimates channel by channel over the whole image and
/// over every block; pushes one unit per (scope, block, channel) that has
/// something to test.
#[allow(clippy::too_many_arguments)]
pub(super) fn compare(
    tally: &mut Tally,
    test: Test,
    subject: &str,
    label: &str,
    x: &Estimate,
    y: &Estimate,
    tiles: &[Block],
    whole: &Block,
    guards: &[&Estimate],
) {
    let max_rel_se = tally.max_rel_se;
    let (units, untestable) = (&mut *tally.units, &mut *tally.untestable);
    for (scope, list) in [
        (Scope::Image, std::slice::from_ref(whole)),
        (Scope::Block, tiles),
    ] {
        for b in list {
            for c in 0..3 {
                let (mx, my): (Moment, Moment) = (block_moment(x, b, c), block_moment(y, b, c));
                // A sum of weighted images hides a component that saw
                // nothing here (a rare event no run caught: mean and
                // variance both 0, so the sum's variance is too small):
                // every strategy that contributes somewhere in the image
                // must have been observed in this block too.
                let parts_ok = guards.iter().all(|g| {
                    let m = block_moment(g, b, c);
                    m.mean != 0.0 || m.var != 0.0
                });
                let (ox, oy) = (
                    x.oracle_var.as_ref().map(|v| block_var(v, b, c)),
                    y.oracle_var.as_ref().map(|v| block_var(v, b, c)),
                );
                if !(parts_ok
                    && clt_ok(&mx, ox, x.dof, max_rel_se)
                    && clt_ok(&my, oy, y.dof, max_rel_se))
                {
                    if mx != my {
                        untestable.push((test, scope, subject.to_string(), *b));
                    }
                    continue;
                }
                if let Some(r) = welch(&mx, &my) {
                    units.push(Unit {
                        test,
                        scope,
                        subject: subject.to_string(),
                        label: label.to_string(),
                        block: *b,
                        channel: c,
                        expected: my.mean,
                        result: r,
                    });
                }
            }
        }
    }
}

/// Test 1: every estimator that covers every path against the reference,
/// by Welch's t per block and per image. Returns the units and the
/// estimators skipped (with why).
pub fn against_reference(
    tally: &mut Tally,
    input: &CheckInput,
    tiles: &[Block],
    whole: &Block,
) -> Vec<(String, String)> {
    let mut skipped = Vec::new();
    let Some((_, reference)) = &input.reference else {
        return skipped;
    };
    for e in &input.estimators {
        let has_delta = input.has_delta.unwrap_or(true);
        if !covers_everything(
            &e.name,
            input.pinhole,
            has_delta,
            input.delta_lights,
            input.max_vertices,
        ) {
            skipped.push((
                e.name.clone(),
                "does not cover every path, so it does not estimate the reference image".into(),
            ));
            continue;
        }
        compare(
            tally,
            Test::Reference,
            &e.name,
            "",
            &e.estimate,
            reference,
            tiles,
            whole,
            &[],
        );
    }
    skipped
}

/// Test 5: every class image of every estimator that test 1 tests,
/// against the reference's class image, as in test 1.
pub fn classes_against_reference(
    tally: &mut Tally,
    input: &CheckInput,
    tiles: &[Block],
    whole: &Block,
) {
    let has_delta = input.has_delta.unwrap_or(true);
    for c in &input.classes {
        for (name, e) in &c.estimators {
            if !covers_everything(
                name,
                input.pinhole,
                has_delta,
                input.delta_lights,
                input.max_vertices,
            ) {
                continue;
            }
            let subject = format!("{name} · {}", c.expression);
            compare(
                tally,
                Test::Class,
                &subject,
                "",
                e,
                &c.reference,
                tiles,
                whole,
                &[],
            );
        }
    }
}

/// The members of test 2 for path length n: every strategy with a
/// non-zero unweighted image, and the sum of the weighted images of that
/// length (variance by the Cauchy–Schwarz bound), which equals the same
/// image exactly when the MIS weights of every path sum to 1.
fn length_members(input: &CheckInput, n: u32) -> (Vec<(String, Estimate)>, Vec<Estimate>) {
    let mut members = Vec::new();
    let mut weighted = Vec::new();
    let mut parts = Vec::new();
    for s in input.pyramid.iter().filter(|s| s.n() == n) {
        if let Some(w) = &s.weighted {
            weighted.push(w);
        }
        if s.unweighted.is_zero() {
            continue;
        }
        members.push((s.name(), s.unweighted.clone()));
        parts.push(s.unweighted.clone());
    }
    if let Some(sum) = Estimate::sum_bound(&weighted) {
        if !sum.is_zero() {
            members.push((format!("Σw(n={n})"), sum));
        }
    }
    (members, parts)
}

/// Test 2: for each path length, all strategies agree: with per-run
/// block means (`run_blocks`, at the block side of `tiles`), paired tests
/// of every strategy against the weighted sum of its length
/// (`paired::agree`); otherwise pairwise Welch tests per block and per
/// image. Needs the pyramid and a scene without delta materials or
/// point/spot lights (otherwise strategies cover different paths).
pub fn strategies_agree(
    tally: &mut Tally,
    input: &CheckInput,
    tiles: &[Block],
    whole: &Block,
    run_blocks: Option<&super::paired::RunBlocks>,
) -> Option<String> {
    if input.pyramid.is_empty() {
        return Some("no pyramid in the store".into());
    }
    match input.has_delta {
        None => return Some("scene unknown".into()),
        Some(true) => {
            return Some("the scene has delta materials: strategies cover different paths".into())
        }
        Some(false) => {}
    }
    if input.delta_lights {
        return Some(
            "the scene has point/spot lights: C[-1,j] covers only the paths from area lights"
                .into(),
        );
    }
    if let Some(rb) = run_blocks {
        let all = rb.tiles();
        if all[..all.len() - 1] == *tiles && rb.runs >= 2 {
            super::paired::agree(tally, input, rb);
            return None;
        }
    }
    for n in 2..=input.max_vertices {
        let (members, parts) = length_members(input, n);
        let part_refs: Vec<&Estimate> = parts.iter().collect();
        let subject = format!("length n={n}");
        for a in 0..members.len() {
            for b in a + 1..members.len() {
                let label = format!("{} vs {}", members[a].0, members[b].0);
                compare(
                    tally,
                    Test::Agreement,
                    &subject,
                    &label,
                    &members[a].1,
                    &members[b].1,
                    tiles,
                    whole,
                    if members[b].0.starts_with('Σ') {
                        &part_refs
                    } else {
                        &[]
                    },
                );
            }
        }
    }
    None
}

/// Test 3: on the furnace, every strategy against Le·a^(n−2), the
/// weighted sum of every length against the same, every estimator and the
/// reference against Σ_{n covered} Le·a^(n−2) (the truncation at
/// max_vertices of Le/(1−a)).
pub fn furnace(tally: &mut Tally, input: &CheckInput, tiles: &[Block], whole: &Block) {
    let Some(f) = input.furnace else {
        return;
    };
    let (w, h) = (input.width, input.height);
    for n in 2..=input.max_vertices {
        let expected = Estimate::constant(w, h, f.per_length(n));
        let mut weighted = Vec::new();
        let mut parts = Vec::new();
        for s in input.pyramid.iter().filter(|s| s.n() == n) {
            if let Some(wt) = &s.weighted {
                weighted.push(wt);
            }
            if input.pinhole && s.j == -1 {
                continue;
            }
            if !s.unweighted.is_zero() {
                parts.push(&s.unweighted);
            }
            let name = s.name();
            compare(
                tally,
                Test::Furnace,
                &name,
                "",
                &s.unweighted,
                &expected,
                tiles,
                whole,
                &[],
            );
        }
        if let Some(sum) = Estimate::sum_bound(&weighted) {
            let name = format!("Σw(n={n})");
            compare(
                tally,
                Test::Furnace,
                &name,
                "",
                &sum,
                &expected,
                tiles,
                whole,
                &parts,
            );
        }
    }
    let total = |name: &str| -> Option<f64> {
        let ns = covered_lengths(name, input.pinhole, input.max_vertices)?;
        Some(ns.iter().map(|&n| f.per_length(n)).sum())
    };
    for e in &input.estimators {
        if let Some(t) = total(&e.name) {
            let expected = Estimate::constant(w, h, t);
            compare(
                tally,
                Test::Furnace,
                &e.name,
                "",
                &e.estimate,
                &expected,
                tiles,
                whole,
                &[],
            );
        }
    }
    if let Some((name, r)) = &input.reference {
        if let Some(t) = total(name) {
            let expected = Estimate::constant(w, h, t);
            let subject = format!("reference ({name})");
            compare(
                tally,
                Test::Furnace,
                &subject,
                "",
                r,
                &expected,
                tiles,
                whole,
                &[],
            );
        }
    }
}

/// The whole image as one block, and the k×k tiles.
pub fn layout(input: &CheckInput, k: u32) -> (Vec<Block>, Block) {
    let whole = blocks(input.width, input.height, 0)[0];
    (blocks(input.width, input.height, k), whole)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;

    fn est(w: u32, h: u32, f: impl Fn(u32) -> f32, var: f32) -> Estimate {
        let mean = Image {
            width: w,
            height: h,
            data: (0..w * h).map(|k| [f(k % w); 3]).collect(),
        };
        let v = Image {
            width: w,
            height: h,
            data: (0..w * h)
                .map(|k| if f(k % w) != 0.0 { [var; 3] } else { [0.0; 3] })
                .collect(),
        };
        Estimate::from_runs(mean, &v, 16)
    }

    /// `compare` at the default guard of 0.03: the units and how many
    /// comparisons the guard left out.
    fn compare_all(
        test: Test,
        x: &Estimate,
        y: &Estimate,
        tiles: &[Block],
        whole: &Block,
        guards: &[&Estimate],
    ) -> (Vec<Unit>, usize) {
        let (mut units, mut untestable) = (Vec::new(), Vec::new());
        let mut tally = Tally {
            units: &mut units,
            untestable: &mut untestable,
            max_rel_se: 0.03,
        };
        compare(&mut tally, test, "s", "x vs y", x, y, tiles, whole, guards);
        (units, untestable.len())
    }

    /// The rare-event false positive of test 2: strategy B saw nothing in
    /// the right half (mean and variance 0), so the weighted sum there is
    /// half of A with a variance far too small. Guarded by the parts, those
    /// blocks are left out; unguarded (the negative control) they are
    /// compared and fail.
    #[test]
    fn sums_with_an_unobserved_part_are_left_out() {
        let (w, h) = (8, 4);
        let a = est(w, h, |_| 1.0, 1e-4);
        let b = est(w, h, |x| if x < 4 { 1.0 } else { 0.0 }, 1e-4);
        let (aw, bw) = (
            est(w, h, |_| 0.5, 2.5e-5),
            est(w, h, |x| if x < 4 { 0.5 } else { 0.0 }, 2.5e-5),
        );
        let sum = Estimate::sum_bound(&[&aw, &bw]).unwrap();
        let tiles = blocks(w, h, 4);
        let whole = Block { x: 0, y: 0, w, h };
        let right = |u: &Unit| u.scope == Scope::Block && u.block.x >= 4;
        let run =
            |guards: &[&Estimate]| compare_all(Test::Agreement, &a, &sum, &tiles, &whole, guards).0;
        let guarded = run(&[&a, &b]);
        assert!(
            guarded.iter().all(|u| !right(u)),
            "right-half blocks were compared"
        );
        assert!(
            guarded
                .iter()
                .any(|u| u.scope == Scope::Block && u.block.x < 4),
            "left half should still be tested"
        );
        let unguarded = run(&[]);
        assert!(
            unguarded.iter().any(|u| right(u) && u.result.p < 1e-6),
            "negative control: without the guard the sum fails"
        );
    }

    /// The rare-mode false positive of test 1: a strategy whose runs saw
    /// only the common 40 % of a block's value (mean 0.4, tiny variance)
    /// against a reference of 1.0. Its variance oracle (what the other
    /// strategies' samples imply: the rare 60 %, seldom sampled, gives a
    /// relative standard error of 0.5) keeps the guard from comparing;
    /// without the oracle (the negative control) Welch's t fails it.
    #[test]
    fn the_variance_oracle_keeps_rare_modes_out_of_the_t_test() {
        let (w, h) = (8, 8);
        let mut x = est(w, h, |_| 0.4, 1e-4);
        let y = est(w, h, |_| 1.0, 1e-6);
        let tiles = blocks(w, h, 4);
        let whole = Block { x: 0, y: 0, w, h };
        let run = |x: &Estimate| compare_all(Test::Reference, x, &y, &tiles, &whole, &[]);
        let (units, _) = run(&x);
        assert!(
            units.iter().any(|u| u.result.p < 1e-6),
            "negative control: without the oracle the block fails"
        );
        // Per-pixel variance of the mean 0.25 → block (16 px) 0.0156, sd 0.125 ≫ 0.03·0.4.
        x.oracle_var = Some(Image {
            width: w,
            height: h,
            data: vec![[0.25; 3]; (w * h) as usize],
        });
        let (units, untestable) = run(&x);
        assert!(
            units.is_empty(),
            "compared despite the oracle: {}",
            units.len()
        );
        assert_eq!(untestable, 3 * (1 + 4));
    }

    /// Test 5's false positive on mirror-caustic (README "Path classes"),
    /// with the measured figures of `power:2 · other`, one 6×6 block,
    /// channel B: its first 16 runs had a mean of 0.0032296 with a block
    /// standard error of 7.74e-5 (they had all missed the class's rare
    /// large contributions: 128 runs give 0.0037555, sd per run 3× as
    /// large), the reference 0.0037631 ± 5.13e-5 over 2048 spp. Per pixel
    /// (36 alike) that is one-run variance 36·16·(7.74e-5)² and reference
    /// variance of the mean 36·(5.13e-5)². Without the reference oracle
    /// (the negative control, the guard before) Welch's t fails the block;
    /// with `class_oracle` (2048 spp against 16 runs × 8 spp) the guard
    /// sees a relative standard error of 0.064 > 0.03 and leaves it out.
    /// With 16× smaller variances on both sides (a well-sampled class) the
    /// same 14 % deficit is still tested and fails: the oracle refuses
    /// sparse blocks, not biased ones.
    #[test]
    fn the_reference_oracle_keeps_a_sparse_class_tail_out_of_test_5() {
        use crate::check::data::class_oracle;
        let (w, h) = (6, 6);
        let tiles = blocks(w, h, 6);
        let whole = Block { x: 0, y: 0, w, h };
        let case = |scale: f32, oracle: bool| {
            let mut x = est(
                w,
                h,
                |_| 0.0032296,
                36.0 * 16.0 * 7.74e-5f32.powi(2) * scale,
            );
            // `est` divides by 16 runs: y.var_mean is 36·(5.13e-5)²·scale
            let y = est(
                w,
                h,
                |_| 0.0037631,
                36.0 * 16.0 * 5.13e-5f32.powi(2) * scale,
            );
            if oracle {
                x.oracle_var = Some(class_oracle(&y.var_mean, 2048, 16, 8));
            }
            compare_all(Test::Class, &x, &y, &tiles, &whole, &[])
        };
        let (units, _) = case(1.0, false);
        let worst = units.iter().map(|u| u.result.t).fold(0.0, f64::min);
        assert!(
            worst < -5.0 && units.iter().any(|u| u.result.p < 1e-6),
            "negative control: without the oracle the block fails (t = {worst})"
        );
        let (units, untestable) = case(1.0, true);
        assert!(
            units.is_empty(),
            "compared despite the oracle: {}",
            units.len()
        );
        assert_eq!(untestable, 3 * 2);
        let (units, _) = case(1.0 / 16.0, true);
        assert!(
            units
                .iter()
                .any(|u| u.result.p < 1e-6 && u.result.t < -20.0),
            "a well-sampled 14 % deficit must still fail"
        );
    }
}
