//! Cornell box: every strategy C_{i,j} of the same path length estimates
//! the same image. For each length n and strategy, the per-run image mean
//! is compared with the balance-weighted image of that length from the
//! same run (a paired t-test over R independent runs: the pairing removes
//! the correlation of strategies that share the walks). Family-wise
//! α = 0.01 with Šidák's correction over all strategies; the negative
//! control (a dropped cosine in C[1,1]) must be rejected.

use crate::common;

use common::{image_mean, sidak, t_test};
use mislab::scene::builtin::builtin;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::Strategy;
use mislab::transport::{render, Estimator, RenderSettings};

const NMAX: u32 = 5;
const RUNS: u64 = 8;
const ALPHA: f64 = 0.01;

/// Failures of the agreement test (strategy names with statistics).
fn disagreements(defect: Defect, print: bool) -> Vec<String> {
    let mut scene = builtin("cornell").unwrap();
    scene.camera = scene.camera.with_resolution(24, 24);
    let est = Estimator::parse("balance").unwrap();
    let strategies = pyramid_strategies(NMAX);
    let mut diffs = vec![Vec::new(); strategies.len()];
    let mut means = vec![0.0; strategies.len()];
    for run in 0..RUNS {
        let mut st = RenderSettings::new(8, NMAX, 500 + run);
        st.pyramid = true;
        st.defect = defect;
        let out = render(&scene, &est, &st, &|_| {});
        let mut per_len = vec![0.0; NMAX as usize + 1];
        for (k, (_, _, w)) in out.pyramid.iter().enumerate() {
            per_len[strategies[k].n()] += image_mean(w);
        }
        for (k, (_, u, _)) in out.pyramid.iter().enumerate() {
            let m = image_mean(u);
            means[k] += m / RUNS as f64;
            diffs[k].push(m - per_len[strategies[k].n()]);
        }
    }
    // pinhole camera: C[i,-1] cannot produce anything and is left out
    let tested: Vec<usize> = (0..strategies.len())
        .filter(|&k| strategies[k].j() != -1)
        .collect();
    let level = sidak(ALPHA, tested.len());
    let mut fails = Vec::new();
    for &k in &tested {
        let st = strategies[k];
        let (t, p) = t_test(&diffs[k], 0.0);
        if print {
            println!(
                "{st} (n = {}): image mean {:.5}, t = {t:+.2}, p = {p:.3}",
                st.n(),
                means[k]
            );
        }
        if p < level {
            fails.push(format!("{st}: t = {t:.2}, p = {p:.2e}"));
        }
    }
    fails
}

#[test]
fn strategies_of_one_length_agree_on_the_cornell_box() {
    let fails = disagreements(Defect::None, true);
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

#[test]
fn negative_control_dropped_cosine_disagrees() {
    let fails = disagreements(Defect::DropConnectionCosine(Strategy::new(1, 1)), false);
    assert!(
        fails.iter().any(|f| f.starts_with("C[1,1]")),
        "dropped cosine not detected: {fails:?}"
    );
}
