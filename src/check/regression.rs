//! The built-in regression suite (`mislab check --suite regression`,
//! `make check`): a fixed set of small experiments, shipped as the specs
//! `experiments/regression/*.json` (compiled in), chosen so that every
//! strategy class has finite variance and real weight somewhere:
//!
//! - `furnace`: the built-in furnace (60° field of view) with a thin lens,
//!   so that every C[i,j] up to 5 vertices, C[i,−1] included, is tested
//!   against the analytic answer Le·a^(n−2) (test 3);
//! - `veach-mis`: glossy plates and four lights of very different power;
//! - `cornell`: the Cornell box (diffuse, one area light);
//! - `mirror-caustic`: delta materials (tests 1 and 3 only; strategies
//!   cover different paths, so test 2 does not apply);
//! - `material-zoo`: the materials the others lack (GGX and Beckmann
//!   conductors, rough glass, diffuse transmission, a `Sum`, a texture),
//!   added when a mutation-testing sample showed that no scene of the
//!   suite evaluated a rough conductor's pdf or Fresnel term.
//!
//! Besides each experiment's check, the suite states its power: for every
//! strategy the best (smallest) detectable bias over the suite
//! ([`best`]), and whether every C[i,j] up to [`TARGET_VERTICES`] vertices
//! reaches [`TARGET_MDB`] on at least one scene ([`missed_target`]).

use anyhow::Result;

use super::detect::percent;
use super::Report;
use crate::experiment::Spec;
use crate::transport::render::pyramid_strategies;

/// The suite's specs: (file name, text).
pub const REGRESSION: [(&str, &str); 5] = [
    (
        "furnace.json",
        include_str!("../../experiments/regression/furnace.json"),
    ),
    (
        "veach-mis.json",
        include_str!("../../experiments/regression/veach-mis.json"),
    ),
    (
        "cornell.json",
        include_str!("../../experiments/regression/cornell.json"),
    ),
    (
        "mirror-caustic.json",
        include_str!("../../experiments/regression/mirror-caustic.json"),
    ),
    (
        "material-zoo.json",
        include_str!("../../experiments/regression/material-zoo.json"),
    ),
];

/// Every strategy with at most this many vertices must be detectable at
/// [`TARGET_MDB`] on some scene of the suite.
pub const TARGET_VERTICES: u32 = 5;

/// The suite's power target: a relative bias of 1 % in any strategy
/// C[i,j] up to [`TARGET_VERTICES`] vertices fails the suite (power 0.8).
pub const TARGET_MDB: f64 = 0.01;

/// The specs of the suite `name` (only "regression" exists).
pub fn specs(name: &str) -> Result<Vec<Spec>> {
    if name != "regression" {
        anyhow::bail!("unknown suite '{name}' (the one suite is 'regression')");
    }
    REGRESSION
        .iter()
        .map(|(file, text)| Spec::parse(text, &format!("experiments/regression/{file}")))
        .collect()
}

/// The best detectable bias of one estimator or strategy over a suite.
#[derive(Clone, Debug, PartialEq)]
pub struct Best {
    pub name: String,
    pub kind: String,
    pub mdb: Option<f64>,
    /// The experiment and test giving it.
    pub experiment: String,
    pub via: String,
}

/// Per name (estimators and strategies, first-seen order), the smallest
/// detectable bias over `reports`.
pub fn best(reports: &[Report]) -> Vec<Best> {
    let mut out: Vec<Best> = Vec::new();
    for r in reports {
        for d in &r.detectable {
            let cand = Best {
                name: d.name.clone(),
                kind: d.kind.clone(),
                mdb: d.mdb,
                experiment: r.experiment.clone(),
                via: d.via.clone(),
            };
            match out.iter_mut().find(|b| b.name == d.name) {
                None => out.push(cand),
                Some(b) => {
                    if d.mdb.is_some_and(|m| b.mdb.is_none_or(|x| m < x)) {
                        *b = cand;
                    }
                }
            }
        }
    }
    out
}

/// The strategies C[i,j] with at most [`TARGET_VERTICES`] vertices whose
/// best detectable bias is above [`TARGET_MDB`] (or that no scene tested).
pub fn missed_target(best: &[Best]) -> Vec<String> {
    pyramid_strategies(TARGET_VERTICES)
        .iter()
        .map(|s| s.to_string())
        .filter(|name| {
            !best
                .iter()
                .any(|b| &b.name == name && b.mdb.is_some_and(|m| m <= TARGET_MDB))
        })
        .collect()
}

/// The table of [`best`]: name, best detectable bias, where.
pub fn best_table(best: &[Best]) -> String {
    let mut lines = vec![[
        "estimator / strategy".to_string(),
        "best MDB".into(),
        "experiment".into(),
        "test".into(),
    ]];
    for b in best {
        lines.push([
            b.name.clone(),
            b.mdb.map_or("-".into(), percent),
            b.experiment.clone(),
            b.via.clone(),
        ]);
    }
    let mut width = [0usize; 4];
    for l in &lines {
        for (c, s) in l.iter().enumerate() {
            width[c] = width[c].max(s.chars().count());
        }
    }
    let mut out = String::new();
    for l in &lines {
        let cells: Vec<String> = l
            .iter()
            .enumerate()
            .map(|(c, s)| format!("{s}{}", " ".repeat(width[c] - s.chars().count())))
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Detectable;

    #[test]
    fn specs_parse_and_best_takes_the_smallest() {
        let s = specs("regression").unwrap();
        assert_eq!(s.len(), REGRESSION.len());
        assert!(s.iter().any(|x| x.scene == "material-zoo"));
        assert!(specs("nope").is_err());
        let det = |name: &str, mdb: Option<f64>| Detectable {
            name: name.into(),
            kind: "strategy".into(),
            mdb,
            via: "3 furnace image".into(),
            tested: mdb.is_some_and(|m| m <= 0.02),
        };
        let report = |exp: &str, d: Vec<Detectable>| Report {
            experiment: exp.into(),
            detectable: d,
            ..Default::default()
        };
        let b = best(&[
            report("a", vec![det("C[0,1]", Some(0.03)), det("C[1,1]", None)]),
            report("b", vec![det("C[0,1]", Some(0.004))]),
        ]);
        assert_eq!(b[0].mdb, Some(0.004));
        assert_eq!(b[0].experiment, "b");
        assert_eq!(b[1].mdb, None);
        let missed = missed_target(&b);
        assert!(!missed.contains(&"C[0,1]".to_string()));
        assert!(missed.contains(&"C[1,1]".to_string()));
        assert!(best_table(&b).contains("0.40 %"));
    }
}
