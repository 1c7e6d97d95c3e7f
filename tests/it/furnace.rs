//! Furnace tests: every strategy C_{i,j}, unweighted, for every path
//! length, against the closed form Le·a^(n−2); every combination against
//! Σ_n Le·a^(n−2) truncated at the maximum number of vertices.
//!
//! Each render's image mean is one sample; R independent renders (fixed
//! seeds) give a one-sample t-test per quantity. Family-wise significance
//! α = 0.01 with Šidák's correction over all tests of a file. Negative
//! controls: the same machinery must reject a dropped connection cosine
//! and a dropped Russian-roulette factor.

use crate::common;

use common::pyramid::{self, PyramidRuns};
use common::{image_mean, sidak, t_test};
use mislab::scene::builtin::furnace_with;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::Strategy;
use mislab::transport::{render, Estimator, RenderSettings};

const ALBEDO: f32 = 0.5;
const LE: f32 = 1.0;
const NMAX: u32 = 5;
const RUNS: u64 = 10;
const SPP: u32 = 24;
const ALPHA: f64 = 0.01;

fn scene() -> mislab::scene::Scene {
    let mut s = furnace_with(ALBEDO, LE, 0.45).unwrap();
    s.camera = s.camera.with_resolution(24, 24);
    s
}

fn expected(n: u32) -> f64 {
    (LE * ALBEDO.powi(n as i32 - 2)) as f64
}

fn total() -> f64 {
    (2..=NMAX).map(expected).sum()
}

fn pyramid_runs(est: &str, defect: Defect) -> PyramidRuns {
    pyramid::pyramid_runs(&scene(), est, defect, NMAX, RUNS, SPP, 1000)
}

/// Runs all checks of a pyramid render; returns the failures.
fn pyramid_failures(r: &PyramidRuns, level: f64, print: bool) -> Vec<String> {
    let expected_st = |st: Strategy| expected(st.n() as u32);
    pyramid::pyramid_failures(r, "balance", &expected_st, &expected, level, 0.0, print)
}

const COMBINATIONS: &[&str] = &[
    "pt",
    "nee",
    "lt",
    "lt-nee",
    "uniform",
    "power",
    "power:3",
    "max",
    "cutoff:0.1",
    "family:i=1",
    "family:j=1",
    "C[1,1]",
];

/// Number of tests in this file (for Šidák).
fn tests_in_file() -> usize {
    pyramid_strategies(NMAX).len() + (NMAX as usize - 1) + 1 + COMBINATIONS.len()
}

#[test]
fn every_strategy_and_length_matches_the_closed_form() {
    let level = sidak(ALPHA, tests_in_file());
    let r = pyramid_runs("balance", Defect::None);
    let fails = pyramid_failures(&r, level, true);
    assert!(
        fails.is_empty(),
        "per-test level {level:.2e}:\n{}",
        fails.join("\n")
    );
}

#[test]
fn every_combination_matches_the_truncated_series() {
    let level = sidak(ALPHA, tests_in_file());
    let scene = scene();
    let mut fails = Vec::new();
    for name in COMBINATIONS {
        let est = Estimator::parse(name).unwrap();
        let expect = match est {
            Estimator::Strategy(st) => expected(st.n() as u32),
            _ => total(),
        };
        let means: Vec<f64> = (0..RUNS)
            .map(|run| {
                image_mean(
                    &render(
                        &scene,
                        &est,
                        &RenderSettings::new(SPP, NMAX, 77 + run),
                        &|_| {},
                    )
                    .image,
                )
            })
            .collect();
        let (t, p) = t_test(&means, expect);
        println!(
            "{name:>12}: mean {:.5} expected {expect:.5} t {t:+.2} p {p:.3}",
            means.iter().sum::<f64>() / RUNS as f64
        );
        if p < level {
            fails.push(format!("{name}: t = {t:.2}, p = {p:.2e}"));
        }
    }
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

#[test]
fn negative_control_dropped_cosine_is_detected() {
    let level = sidak(ALPHA, tests_in_file());
    let r = pyramid_runs("balance", Defect::DropConnectionCosine(Strategy::new(1, 1)));
    let fails = pyramid_failures(&r, level, false);
    assert!(
        fails.iter().any(|f| f.starts_with("C[1,1] unweighted")),
        "the dropped cosine went unnoticed: {fails:?}"
    );
}

#[test]
fn negative_control_dropped_russian_roulette_is_detected() {
    let level = sidak(ALPHA, tests_in_file());
    let r = pyramid_runs("balance", Defect::DropRussianRoulette);
    let fails = pyramid_failures(&r, level, false);
    assert!(
        fails.iter().any(|f| f.starts_with("balance image")),
        "the dropped RR factor went unnoticed: {fails:?}"
    );
}
