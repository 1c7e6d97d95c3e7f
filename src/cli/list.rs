//! `mislab list`: the built-in scenes and the estimator name forms.

use anyhow::Result;
use mislab::scene::builtin::BUILTIN_SCENES;

/// The estimator name forms `--estimator` accepts (docs/notation.md#estimators
/// and #combining-strategies), with one line each.
pub const ESTIMATOR_FORMS: &[(&str, &str)] = &[
    (
        "C[i,j]",
        "one strategy alone: light vertices x_0..x_i joined to eye vertices y_0..y_j (i, j >= -1)",
    ),
    (
        "family:i=K",
        "for each path length, the strategy with i = K (nearest valid one if impossible)",
    ),
    (
        "family:j=K",
        "for each path length, the strategy with j = K (nearest valid one if impossible)",
    ),
    ("pt", "path tracing, BSDF sampling only (= family:i=-1)"),
    (
        "nee",
        "path tracing with next-event estimation (C[-1,1] for n = 2, C[0,n-2] for n >= 3)",
    ),
    (
        "lt",
        "light tracing, the light walk hits the lens (= family:j=-1)",
    ),
    (
        "lt-nee",
        "light tracing connecting to a lens sample (= family:j=0)",
    ),
    (
        "uniform",
        "all strategies, weight 1/(number that can produce the path)",
    ),
    ("balance | bdpt", "all strategies, balance heuristic"),
    (
        "power | power:β",
        "all strategies, power heuristic (β = 2 by default)",
    ),
    (
        "max",
        "all strategies, the one with the largest density takes the path",
    ),
    (
        "cutoff:α",
        "all strategies, balance among those with p >= α·max p",
    ),
];

/// The listing, one line per entry.
pub fn lines() -> Vec<String> {
    let mut out = vec!["Built-in scenes (--scene NAME):".to_string()];
    let w = BUILTIN_SCENES
        .iter()
        .map(|(n, _)| n.len())
        .max()
        .unwrap_or(0);
    out.extend(
        BUILTIN_SCENES
            .iter()
            .map(|(n, d)| format!("  {n:<w$}  {d}")),
    );
    out.push(String::new());
    out.push("Estimators (--estimator NAME):".to_string());
    let w = ESTIMATOR_FORMS
        .iter()
        .map(|(n, _)| n.chars().count())
        .max()
        .unwrap_or(0);
    for (n, d) in ESTIMATOR_FORMS {
        let pad = w - n.chars().count();
        out.push(format!("  {n}{}  {d}", " ".repeat(pad)));
    }
    out
}

pub fn run() -> Result<()> {
    super::print_out(&(lines().join("\n") + "\n"))
}
