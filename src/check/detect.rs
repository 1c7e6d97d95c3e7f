//! What a PASS of `check` rules out: the minimum detectable bias
//! (`check::power`) of every unit at its group's level, the smallest one
//! of every estimator and strategy (as subject of a test, or as one side
//! of a test 2 comparison), the "not tested" verdict above
//! `CheckConfig::max_mdb`, and the headline that says all of it in one line.

use std::collections::BTreeMap;

use super::data::CheckInput;
use super::power::detectable_bias;
use super::report::{Detectable, Group, LeftOut};
use super::{CheckConfig, Scope, Test, Unit};

/// Per unit, its relative minimum detectable bias at its group's Šidák
/// level (`Group::level`, α/G split over the group's m p-values).
pub(super) fn unit_detectable_bias(units: &[Unit], groups: &[Group]) -> Vec<Option<f64>> {
    let level: BTreeMap<(Test, Scope), f64> = groups
        .iter()
        .map(|g| ((g.test, g.scope), g.level))
        .collect();
    units
        .iter()
        .map(|u| {
            let a = level[&(u.test, u.scope)];
            detectable_bias(u.result.se, u.result.dof, a, u.expected)
        })
        .collect()
}

/// The estimators and strategies a unit tests: its subject for tests 1
/// and 3, both sides of a test 2 comparison ("A vs B", the weighted sums
/// Σw left out).
fn members(u: &Unit) -> Vec<&str> {
    match u.test {
        Test::Agreement => u
            .label
            .split(" vs ")
            .map(|m| m.trim_end_matches(" (paired)").trim())
            .filter(|m| !m.starts_with('Σ'))
            .collect(),
        _ => vec![u.subject.as_str()],
    }
}

/// The smallest detectable bias of every estimator and of every strategy
/// that produces paths (non-zero unweighted image), in input order.
pub(super) fn detectables(
    input: &CheckInput,
    config: &CheckConfig,
    units: &[Unit],
    unit_mdb: &[Option<f64>],
    k: u32,
) -> Vec<Detectable> {
    let mut best: BTreeMap<&str, (f64, &Unit)> = BTreeMap::new();
    for (u, d) in units.iter().zip(unit_mdb) {
        let Some(d) = *d else { continue };
        for m in members(u) {
            if best.get(m).is_none_or(|(b, _)| d < *b) {
                best.insert(m, (d, u));
            }
        }
    }
    let names = (input
        .estimators
        .iter()
        .map(|e| (e.name.clone(), "estimator")))
    .chain(
        input
            .pyramid
            .iter()
            .filter(|s| !s.unweighted.is_zero())
            .map(|s| (s.name(), "strategy")),
    );
    names
        .map(|(name, kind)| {
            let found = best.get(name.as_str());
            let via = found.map_or(String::new(), |(_, u)| {
                let scope = match u.scope {
                    Scope::Image => "image".to_string(),
                    Scope::Block => format!("{k}x{k}"),
                };
                format!("{} {scope}", u.test.label())
            });
            let mdb = found.map(|(d, _)| *d);
            Detectable {
                name,
                kind: kind.into(),
                mdb,
                via,
                tested: mdb.is_some_and(|d| d <= config.max_mdb),
            }
        })
        .collect()
}

/// A relative figure as a percentage with two significant digits.
pub fn percent(d: f64) -> String {
    let p = 100.0 * d;
    if p < 1.0 {
        format!("{p:.2} %")
    } else if p < 10.0 {
        format!("{p:.1} %")
    } else {
        format!("{p:.0} %")
    }
}

/// "PASS (0 of 12 rows failed at α = 0.01); smallest detectable bias:
/// balance 0.21 %, C[1,1] 0.9 %; not tested (above 2 %): C[2,1] 3.1 %;
/// CLT guard left out 4 % of test 1 block units, 37 % of strategy-block
/// units (tests 2–3)".
pub(super) fn headline(
    pass: bool,
    failed: usize,
    rows: usize,
    detectable: &[Detectable],
    left_out: &[LeftOut],
    config: &CheckConfig,
) -> String {
    let mut parts = vec![format!(
        "{} ({failed} of {rows} rows failed at α = {})",
        if pass { "PASS" } else { "FAIL" },
        config.alpha
    )];
    let fmt = |d: &Detectable| match d.mdb {
        Some(m) => format!("{} {}", d.name, percent(m)),
        None => format!("{} (no unit)", d.name),
    };
    let tested: Vec<String> = detectable.iter().filter(|d| d.tested).map(fmt).collect();
    let not: Vec<String> = detectable.iter().filter(|d| !d.tested).map(fmt).collect();
    if !tested.is_empty() {
        parts.push(format!("smallest detectable bias: {}", tested.join(", ")));
    }
    if !not.is_empty() {
        parts.push(format!(
            "not tested (smallest detectable bias above {}): {}",
            percent(config.max_mdb),
            not.join(", ")
        ));
    }
    let share = |f: &dyn Fn(&LeftOut) -> bool| {
        let (o, t) = left_out
            .iter()
            .filter(|l| l.scope != "image" && f(l))
            .fold((0, 0), |(a, b), l| (a + l.left_out, b + l.tested));
        (o + t > 0).then(|| 100.0 * o as f64 / (o + t) as f64)
    };
    let mut guard = Vec::new();
    if let Some(s) = share(&|l| l.test.starts_with('1')) {
        guard.push(format!("{s:.0} % of test 1 block units"));
    }
    if let Some(s) = share(&|l| !l.test.starts_with('1')) {
        guard.push(format!("{s:.0} % of strategy-block units (tests 2-3)"));
    }
    if !guard.is_empty() {
        parts.push(format!("CLT guard left out {}", guard.join(", ")));
    }
    parts.join("; ")
}
