//! `mislab list`: the built-in scenes and the estimator name forms.

use anyhow::Result;
use clap::Args;
use mislab::scene::builtin::BUILTIN_SCENES;
use mislab::transport::estimator::ESTIMATOR_FORMS;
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
