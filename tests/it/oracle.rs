//! The variance oracle of `check` (`bdpt::oracle_terms`): on the furnace,
//! where every strategy samples every path well (inside a sphere the
//! geometry term is constant), the balance-mixture second moment of each
//! strategy C[i,j] alone must equal the second moment of that strategy's
//! own per-pass pixel estimate X.
//!
//! Each render is one pass (spp = 1) with a fixed seed; per render r and
//! strategy, D_r = mean over pixels and channels of (M_r − X_r² + c·I²)
//! where I = Le·a^(n−2) is the known pixel value and c = 1 − 1/(W·H) for
//! the light-side strategies (the pass sums W·H independent light
//! subpaths, so E[X²] = M + (1 − 1/(W·H))·I²) and 0 for the eye-side ones.
//! E[D_r] = 0; one-sample t-test per strategy, Šidák over the strategies
//! at family-wise α = 0.01. Negative control: the oracle without its
//! density ratio p_t/p_m (`Defect::OracleWithoutRatio`) must be rejected.

use crate::common;

use common::{sidak, t_test};
use mislab::scene::builtin::furnace_with;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::{render, Estimator, RenderSettings};

const ALBEDO: f32 = 0.5;
const NMAX: u32 = 4;
const RES: u32 = 8;
const RENDERS: u64 = 200;
const ALPHA: f64 = 0.01;

/// Per strategy: (name, p-value, mean of D, mean of the oracle M).
fn oracle_vs_observed(defect: Defect) -> Vec<(String, f64, f64, f64)> {
    let mut scene = furnace_with(ALBEDO, 1.0, 0.3).unwrap();
    scene.camera = scene.camera.with_resolution(RES, RES);
    let est = Estimator::parse("balance").unwrap();
    let strategies = pyramid_strategies(NMAX);
    let lights = (RES * RES) as f64;
    let mut d: Vec<Vec<f64>> = vec![Vec::new(); strategies.len()];
    let mut m: Vec<f64> = vec![0.0; strategies.len()];
    for r in 0..RENDERS {
        let mut st = RenderSettings::new(1, NMAX, 31_000 + r);
        st.pyramid = true;
        st.oracle = true;
        st.defect = defect;
        let out = render(&scene, &est, &st, &|_| {});
        assert_eq!(out.oracle.len(), strategies.len());
        for (k, &s) in strategies.iter().enumerate() {
            let value = (ALBEDO as f64).powi(s.n() as i32 - 2);
            let c = if s.j() <= 0 { 1.0 - 1.0 / lights } else { 0.0 };
            let x = &out.pyramid[k].1;
            let (mut sum, mut msum) = (0.0, 0.0);
            for (px, o) in x.data.iter().zip(&out.oracle[k].data) {
                for ch in 0..3 {
                    let (x, o) = (px[ch] as f64, o[ch] as f64);
                    sum += o - x * x + c * value * value;
                    msum += o;
                }
            }
            let count = 3.0 * x.data.len() as f64;
            d[k].push(sum / count);
            m[k] += msum / count / RENDERS as f64;
        }
    }
    strategies
        .iter()
        .enumerate()
        .map(|(k, st)| {
            let (_, p) = t_test(&d[k], 0.0);
            let mean = d[k].iter().sum::<f64>() / d[k].len() as f64;
            (st.to_string(), p, mean, m[k])
        })
        .collect()
}

#[test]
fn oracle_second_moments_match_each_strategy_alone_on_the_furnace() {
    let rows = oracle_vs_observed(Defect::None);
    let level = sidak(ALPHA, rows.len());
    for (name, p, d, m) in &rows {
        println!("{name}: mean D = {d:+.3e} (oracle M = {m:.4}), p = {p:.4}");
    }
    for (name, p, _, m) in &rows {
        assert!(*m > 0.0, "{name}: the oracle saw nothing");
        assert!(*p >= level, "{name}: p = {p} < {level}");
    }
}

#[test]
fn negative_control_an_oracle_without_the_density_ratio_is_rejected() {
    let rows = oracle_vs_observed(Defect::OracleWithoutRatio);
    let level = sidak(ALPHA, rows.len());
    let rejected: Vec<&String> = rows.iter().filter(|r| r.1 < level).map(|r| &r.0).collect();
    println!("rejected: {rejected:?}");
    assert!(
        !rejected.is_empty(),
        "the wrong oracle went unnoticed: {rows:?}"
    );
}
