//! The in-pass covariance of the strategies of one length
//! (`RenderSettings::covariance`, src/transport/render/covariance.rs)
//! against the one from independent runs (`experiment::decomposition`):
//! both estimate Σ_{s≠s'} Cov(Y_s, Y_s') of one run's length-n image.
//!
//! Built-in Cornell box at 20×20, 5 vertices, balance, 2 spp, R = 40
//! pyramid runs, seed hash(7, r). Per pixel P (mean of the channels),
//! d_P = (from runs: Var_R(Σ_s Y_s) − Σ_s Var_R(Y_s)) − (in-pass, mean over
//! the runs); per length n = 2..5 the z-score of the mean of d over the
//! pixels (pixels taken as independent), two-sided, family significance
//! α = 0.01 over the four lengths (Bonferroni: |z| < 3.23 each).
//! Negative control: the same runs with the in-pass estimate divided by N
//! instead of N − 1 (`Defect::CovarianceWithoutBessel`, half the estimate
//! at 2 spp): some length must fail. Measured (this seed): z = 1.79,
//! 0.10, −2.89, −0.68 for n = 2..5; without Bessel n = 5 gives z = 4.77
//! (in pass 1.23e-5 against 2.29e-5 from the runs). `--nocapture` prints
//! them.

use mislab::rng::hash_key;
use mislab::scene::builtin::builtin;
use mislab::transport::bdpt::Defect;
use mislab::transport::{render, Estimator, RenderOutput, RenderSettings};

use crate::common::mean_se;

const RUNS: u64 = 40;
const MAX_VERTICES: u32 = 5;
/// Two-sided, 0.01 / 4 per length.
const Z_CRIT: f64 = 3.23;

fn runs(defect: Defect) -> Vec<RenderOutput> {
    let mut scene = builtin("cornell").unwrap();
    scene.camera = scene.camera.with_resolution(20, 20);
    let est = Estimator::parse("balance").unwrap();
    (0..RUNS)
        .map(|r| {
            let mut st = RenderSettings::new(2, MAX_VERTICES, hash_key(&[7, r]));
            st.pyramid = true;
            st.covariance = true;
            st.defect = defect;
            render(&scene, &est, &st, &|_| {})
        })
        .collect()
}

/// Per length, the z-score of (from runs − in pass) over the pixels, and
/// both means.
fn z_scores(out: &[RenderOutput]) -> Vec<(f64, f64, f64)> {
    let pixels = out[0].image.data.len();
    let r = out.len() as f64;
    let var = |xs: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = xs.collect();
        let m = v.iter().sum::<f64>() / r;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (r - 1.0)
    };
    let mut z = Vec::new();
    let mut k = 0;
    for n in 2..=MAX_VERTICES as usize {
        let strategies = k..k + n + 1;
        k += n + 1;
        assert!(out[0].pyramid[strategies.end - 1]
            .0
            .contains(&format!("{},-1]", n - 1)));
        let (mut d, mut runs_sum, mut pass_sum) = (Vec::new(), 0.0, 0.0);
        for p in 0..pixels {
            let (mut from_runs, mut in_pass) = (0.0, 0.0);
            for c in 0..3 {
                let y = |o: &RenderOutput, s: usize| o.pyramid[s].2.data[p][c] as f64;
                let total = var(&mut out
                    .iter()
                    .map(|o| strategies.clone().map(|s| y(o, s)).sum()));
                let parts: f64 = strategies
                    .clone()
                    .map(|s| var(&mut out.iter().map(|o| y(o, s))))
                    .sum();
                from_runs += (total - parts) / 3.0;
                in_pass += out
                    .iter()
                    .map(|o| o.covariance[n - 2].data[p][c] as f64)
                    .sum::<f64>()
                    / r
                    / 3.0;
            }
            runs_sum += from_runs;
            pass_sum += in_pass;
            d.push(from_runs - in_pass);
        }
        let (m, se) = mean_se(&d);
        z.push((m / se, runs_sum / pixels as f64, pass_sum / pixels as f64));
    }
    z
}

#[test]
fn in_pass_covariance_agrees_with_the_runs_and_the_negative_control_fails() {
    let good = z_scores(&runs(Defect::None));
    for (l, (z, a, b)) in good.iter().enumerate() {
        println!(
            "n = {}: from runs {a:.3e}, in pass {b:.3e}, z = {z:.2}",
            l + 2
        );
    }
    assert!(
        good.iter().all(|(z, _, _)| z.abs() < Z_CRIT),
        "in-pass and from-runs covariance disagree: {good:?}"
    );
    // the longest length has a clear covariance (cornell: +15 % and more)
    let (_, a, b) = good[good.len() - 1];
    assert!(a > 0.0 && b > 0.0, "{good:?}");
    let bad = z_scores(&runs(Defect::CovarianceWithoutBessel));
    for (l, (z, a, b)) in bad.iter().enumerate() {
        println!(
            "without Bessel, n = {}: from runs {a:.3e}, in pass {b:.3e}, z = {z:.2}",
            l + 2
        );
    }
    assert!(
        bad.iter().any(|(z, _, _)| z.abs() >= Z_CRIT),
        "the negative control passed: {bad:?}"
    );
}
