//! `mislab list`: the built-in scenes and the estimator name forms.

use anyhow::Result;
use clap::Args;
use mislab::scene::builtin::BUILTIN_SCENES;
use serde::Serialize;

/// Arguments of `mislab list`.
#[derive(Args, Debug, Clone)]
pub struct ListArgs {
    /// Print the listing as JSON: `{"scenes": [{"name", "description"}],
    /// "estimators": [{"form", "description"}]}`.
    #[arg(long)]
    pub json: bool,
}

/// One built-in scene of the JSON listing.
#[derive(Serialize, Debug, PartialEq)]
pub struct SceneEntry {
    /// The scene name (`--scene NAME`).
    pub name: &'static str,
    pub description: &'static str,
}

/// The JSON listing (`mislab list --json`).
#[derive(Serialize, Debug)]
pub struct Listing {
    pub scenes: Vec<SceneEntry>,
    pub estimators: Vec<EstimatorEntry>,
}

/// One estimator name form of the JSON listing.
#[derive(Serialize, Debug, PartialEq)]
pub struct EstimatorEntry {
    pub form: &'static str,
    pub description: &'static str,
}

/// The listing as data.
pub fn listing() -> Listing {
    Listing {
        scenes: BUILTIN_SCENES
            .iter()
            .map(|&(name, description)| SceneEntry { name, description })
            .collect(),
        estimators: ESTIMATOR_FORMS
            .iter()
            .map(|&(form, description)| EstimatorEntry { form, description })
            .collect(),
    }
}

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
    (
        "optimal",
        "all strategies, optimal MIS (Kondapaneni et al. 2019) from an independent pilot (docs/estimators.md)",
    ),
    (
        "optimal:reused",
        "negative control: optimal MIS whose pilot is the run's own first passes (biased by construction)",
    ),
    (
        "variance-aware",
        "all strategies, variance-aware balance (Grittmann et al. 2019) from an independent pilot",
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

pub fn run(args: &ListArgs) -> Result<()> {
    if args.json {
        return super::output::print_json(&listing());
    }
    for l in lines() {
        println!("{l}");
    }
    Ok(())
}
