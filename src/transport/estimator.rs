//! Estimators: which strategies C_{i,j} an image uses and with which
//! weights (docs/notation.md#estimators and #combining-strategies).
//!
//! Names accepted in specs and on the command line:
//! `C[i,j]` (one strategy alone, unweighted, only its path length),
//! `family:i=K`, `family:j=K`, `pt` (= `family:i=-1`), `nee`, `lt`
//! (= `family:j=-1`), `lt-nee` (= `family:j=0`), `uniform`, `balance`
//! (alias `bdpt`), `power` / `power:β` (default β = 2), `max`, `cutoff:α`,
//! and the pilot-based `optimal`, `optimal:reused`, `variance-aware`
//! (`pilot`, docs/estimators.md).

use anyhow::{anyhow, bail, Result};

use super::mis::Combination;
use super::strategy::Strategy;

/// The valid name forms with one line each: the one list that error
/// messages, `mislab list` and its JSON read
/// (docs/notation.md#estimators and #combining-strategies).
pub const ESTIMATOR_FORMS: &[(&str, &str)] = &[
    (
        "C[i,j]",
        "one strategy alone, unweighted: light vertices x_0..x_i joined to eye vertices y_0..y_j (i, j >= -1); only paths of i+j+2 vertices",
    ),
    (
        "family:i=K",
        "single technique: for each path length n, the strategy with i = min(K, n-1)",
    ),
    (
        "family:j=K",
        "single technique: for each path length n, the strategy with j = min(K, n-1)",
    ),
    ("pt", "path tracing, BSDF sampling only (= family:i=-1)"),
    (
        "nee",
        "path tracing with next-event estimation (C[-1,1] for n = 2, C[0,n-2] for n >= 3)",
    ),
    (
        "lt",
        "light tracing, the light walk hits the lens (= family:j=-1; needs --aperture > 0)",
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
        "power | power:beta",
        "all strategies, power heuristic (beta in (0, 100], 2 by default)",
    ),
    (
        "max",
        "all strategies, the one with the largest density takes the path",
    ),
    (
        "cutoff:alpha",
        "all strategies, balance among those with p >= alpha * max p (alpha in [0, 1])",
    ),
    (
        "optimal",
        "all strategies, optimal MIS (Kondapaneni et al. 2019) from an independent pilot of pilot_spp passes",
    ),
    (
        "optimal:reused",
        "negative control: optimal MIS whose pilot is the run's own first passes (biased by construction)",
    ),
    (
        "optimal:progressive",
        "optimal MIS whose α is re-solved from the pilot and the run's earlier passes (after 1, 2, 4, ... passes; slightly biased)",
    ),
    (
        "variance-aware",
        "all strategies, variance-aware balance (Grittmann et al. 2019) from an independent pilot",
    ),
];

#[derive(Clone, Debug, PartialEq)]
pub enum Estimator {
    /// C_{i,j} alone, unweighted.
    Strategy(Strategy),
    /// `family:i=K`.
    FamilyI(i32),
    /// `family:j=K`.
    FamilyJ(i32),
    /// The lecture's ⟨Φ⟩_path,imp,nee.
    Nee,
    /// All strategies combined by a rule.
    Combined(Combination),
}

/// Largest β of `power:β`: r^β of the density ratios r overflows or
/// underflows long before, so that the weights are those of `max`.
pub const MAX_POWER_BETA: f64 = 100.0;

/// Longest canonical estimator name: names become file and folder names
/// of the results store (`estimators/<name>/`), and `power:1e308` written
/// out has 315 characters, more than a file name may have.
pub const MAX_NAME_LEN: usize = 40;

/// The estimators named by a plain word (for "did you mean").
const NAMES: &[&str] = &[
    "pt",
    "nee",
    "lt",
    "lt-nee",
    "uniform",
    "balance",
    "bdpt",
    "power",
    "max",
    "optimal",
    "variance-aware",
];

fn valid_forms() -> String {
    ESTIMATOR_FORMS
        .iter()
        .map(|(f, _)| *f)
        .collect::<Vec<_>>()
        .join(", ")
}

fn parse_index(s: &str, whole: &str) -> Result<i32> {
    match s.trim().parse::<i32>() {
        Ok(k) if k >= -1 => Ok(k),
        _ => bail!("estimator '{whole}': index '{s}' must be an integer >= -1"),
    }
}

impl Estimator {
    /// Parses an estimator name; unknown names list the valid forms.
    pub fn parse(name: &str) -> Result<Estimator> {
        let n = name.trim();
        let est = match n {
            "pt" => Estimator::FamilyI(-1),
            "nee" => Estimator::Nee,
            "lt" => Estimator::FamilyJ(-1),
            "lt-nee" => Estimator::FamilyJ(0),
            "uniform" => Estimator::Combined(Combination::Uniform),
            "balance" | "bdpt" => Estimator::Combined(Combination::Balance),
            "power" => Estimator::Combined(Combination::Power(2.0)),
            "max" => Estimator::Combined(Combination::Maximum),
            "optimal" => Estimator::Combined(Combination::Optimal {
                reused: false,
                progressive: false,
            }),
            "optimal:reused" => Estimator::Combined(Combination::Optimal {
                reused: true,
                progressive: false,
            }),
            "optimal:progressive" => Estimator::Combined(Combination::Optimal {
                reused: false,
                progressive: true,
            }),
            "variance-aware" => Estimator::Combined(Combination::VarianceAware),
            _ => {
                if n.starts_with("C[") {
                    let st = n
                        .parse::<Strategy>()
                        .map_err(|e| anyhow!("estimator {e}"))?;
                    Estimator::Strategy(st)
                } else if let Some(k) = n.strip_prefix("family:i=") {
                    Estimator::FamilyI(parse_index(k, n)?)
                } else if let Some(k) = n.strip_prefix("family:j=") {
                    Estimator::FamilyJ(parse_index(k, n)?)
                } else if let Some(b) = n.strip_prefix("power:") {
                    match b.parse::<f64>() {
                        Ok(beta) if beta > 0.0 && beta <= MAX_POWER_BETA => {
                            Estimator::Combined(Combination::Power(beta))
                        }
                        _ => bail!(
                            "estimator '{n}': beta must be a number in (0, {MAX_POWER_BETA}] (beyond that the power heuristic is the maximum heuristic, `max`)"
                        ),
                    }
                } else if let Some(a) = n.strip_prefix("cutoff:") {
                    match a.parse::<f64>() {
                        Ok(alpha) if (0.0..=1.0).contains(&alpha) => {
                            Estimator::Combined(Combination::Cutoff(alpha))
                        }
                        _ => bail!("estimator '{n}': alpha must be in [0, 1]"),
                    }
                } else {
                    bail!(
                        "unknown estimator '{n}'{}; valid forms: {}",
                        crate::suggest::hint(n, NAMES),
                        valid_forms()
                    );
                }
            }
        };
        let canonical = est.name();
        if canonical.len() > MAX_NAME_LEN {
            bail!(
                "estimator '{n}': its parameter written out is '{canonical}', longer than {MAX_NAME_LEN} characters (it names files of the results store); give it with fewer digits"
            );
        }
        Ok(est)
    }

    /// The canonical name (parses back to the same estimator).
    pub fn name(&self) -> String {
        match self {
            Estimator::Strategy(st) => st.to_string(),
            Estimator::FamilyI(-1) => "pt".into(),
            Estimator::FamilyJ(-1) => "lt".into(),
            Estimator::FamilyJ(0) => "lt-nee".into(),
            Estimator::FamilyI(k) => format!("family:i={k}"),
            Estimator::FamilyJ(k) => format!("family:j={k}"),
            Estimator::Nee => "nee".into(),
            Estimator::Combined(Combination::Uniform) => "uniform".into(),
            Estimator::Combined(Combination::Balance) => "balance".into(),
            Estimator::Combined(Combination::Power(b)) => format!("power:{b}"),
            Estimator::Combined(Combination::Maximum) => "max".into(),
            Estimator::Combined(Combination::Cutoff(a)) => format!("cutoff:{a}"),
            Estimator::Combined(Combination::Optimal {
                progressive: true, ..
            }) => "optimal:progressive".into(),
            Estimator::Combined(Combination::Optimal { reused: false, .. }) => "optimal".into(),
            Estimator::Combined(Combination::Optimal { reused: true, .. }) => {
                "optimal:reused".into()
            }
            Estimator::Combined(Combination::VarianceAware) => "variance-aware".into(),
        }
    }

    /// For single-technique estimators: the one strategy used for paths
    /// of n vertices (None: this estimator uses no strategy for that
    /// length, or it combines strategies).
    pub fn chosen(&self, n: usize) -> Option<Strategy> {
        // C[i, n−2−i] with i clamped to the path: i ∈ −1..=n−1.
        let with_i = |i: i32| Some(Strategy::new(i, n as i32 - 2 - i));
        match *self {
            Estimator::Strategy(st) => (st.n() == n).then_some(st),
            Estimator::FamilyI(k) => with_i(k.min(n as i32 - 1)),
            Estimator::FamilyJ(k) => with_i(n as i32 - 2 - k.min(n as i32 - 1)),
            Estimator::Nee => with_i(if n == 2 { -1 } else { 0 }),
            Estimator::Combined(_) => None,
        }
    }

    /// The combination rule; None for the single-technique estimators
    /// (one strategy per path length, weight 1: [`Estimator::chosen`]).
    pub fn rule(&self) -> Option<Combination> {
        match self {
            Estimator::Combined(c) => Some(*c),
            _ => None,
        }
    }

    /// Does this estimator give C_{i,j} a (possibly) non-zero weight?
    pub fn uses(&self, st: Strategy) -> bool {
        match self {
            Estimator::Combined(_) => true,
            _ => self.chosen(st.n()) == Some(st),
        }
    }

    /// What the estimator cannot produce in a scene with this lens, these
    /// materials and (`delta_lights`) point or spot lights, up to
    /// `max_vertices`: one line each (empty when it covers every path).
    pub fn coverage_notes(
        &self,
        pinhole: bool,
        has_delta: bool,
        delta_lights: bool,
        max_vertices: u32,
    ) -> Vec<String> {
        let mut notes = Vec::new();
        if self.rule().is_some() {
            return notes;
        }
        let name = self.name();
        // The path lengths whose chosen strategy satisfies `cannot`.
        let missed_lengths = |cannot: fn(Strategy) -> bool| -> Vec<String> {
            (2..=max_vertices as usize)
                .filter(|&n| self.chosen(n).is_some_and(cannot))
                .map(|n| n.to_string())
                .collect()
        };
        if delta_lights {
            let missed = missed_lengths(|st| st.i() == -1);
            if !missed.is_empty() {
                notes.push(format!(
                    "{name}: the scene has point/spot lights (delta positions), which no walk can hit: C[-1,j] cannot produce any path that starts on them; such paths of {} vertices are missed (light that arrives only from point/spot lights renders black; use nee, bdpt or another estimator with connections)",
                    missed.join(", ")
                ));
            }
        }
        if pinhole {
            let missed = missed_lengths(|st| st.j() == -1);
            if !missed.is_empty() {
                notes.push(format!(
                    "{name}: with a pinhole camera C[i,-1] cannot produce any path; paths of {} vertices are missed (use --aperture > 0)",
                    missed.join(", ")
                ));
            }
        }
        if let Estimator::Strategy(st) = *self {
            notes.push(format!(
                "{name}: a single strategy estimates only the paths of {} vertices",
                st.n()
            ));
        }
        if has_delta {
            let uses_connection = (2..=max_vertices as usize)
                .any(|n| self.chosen(n).is_some_and(|st| st.i() >= 0 && st.j() >= 0));
            if uses_connection {
                notes.push(format!(
                    "{name}: the scene has delta materials (mirror/glass); paths whose chosen connection touches a delta vertex are missed"
                ));
            }
        }
        notes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for n in [
            "C[-1,3]",
            "C[2,-1]",
            "family:i=2",
            "family:j=1",
            "pt",
            "nee",
            "lt",
            "lt-nee",
            "uniform",
            "balance",
            "power:2",
            "power:3.5",
            "max",
            "cutoff:0.1",
            "optimal",
            "optimal:reused",
            "optimal:progressive",
            "variance-aware",
        ] {
            let e = Estimator::parse(n).unwrap();
            assert_eq!(Estimator::parse(&e.name()).unwrap(), e, "{n}");
        }
        assert_eq!(
            Estimator::parse("bdpt").unwrap(),
            Estimator::parse("balance").unwrap()
        );
        let err = Estimator::parse("foo").unwrap_err().to_string();
        assert!(
            err.contains("family:i=K") && err.contains("cutoff:alpha"),
            "{err}"
        );
        assert!(Estimator::parse("C[-2,1]").is_err());
        let err = Estimator::parse("C[-2,1]").unwrap_err().to_string();
        assert!(
            err.contains("estimator 'C[-2,1]'") && err.contains(">= -1"),
            "{err}"
        );
        assert!(Estimator::parse("cutoff:2").is_err());
        // parameters whose canonical name cannot be a file name, or out of range
        for bad in [
            "power:1e308",
            "power:0",
            "power:inf",
            "power:NaN",
            "cutoff:1e-300",
            "cutoff:NaN",
        ] {
            assert!(Estimator::parse(bad).is_err(), "{bad}");
        }
        assert!(Estimator::parse("power:100").is_ok() && Estimator::parse("cutoff:1e-6").is_ok());
    }

    #[test]
    fn families_follow_notation_md() {
        let s = |e: &Estimator, n: usize| e.chosen(n).map(Strategy::s);
        // pt: C[-1,n-1], i.e. s = 0
        assert_eq!(s(&Estimator::parse("pt").unwrap(), 5), Some(0));
        // nee: C[-1,1] for n = 2, C[0,n-2] else
        let nee = Estimator::parse("nee").unwrap();
        assert_eq!((s(&nee, 2), s(&nee, 4)), (Some(0), Some(1)));
        // lt: C[n-1,-1] = s = n; lt-nee: C[n-2,0] = s = n-1
        assert_eq!(s(&Estimator::parse("lt").unwrap(), 4), Some(4));
        assert_eq!(s(&Estimator::parse("lt-nee").unwrap(), 4), Some(3));
        // family:i=2 falls back for short paths: n = 2 -> i = 1 (s = 2)
        let f = Estimator::parse("family:i=2").unwrap();
        assert_eq!((s(&f, 2), s(&f, 3), s(&f, 6)), (Some(2), Some(3), Some(3)));
        let g = Estimator::parse("family:j=1").unwrap();
        assert_eq!((s(&g, 2), s(&g, 5)), (Some(0), Some(3)));
        assert_eq!(
            Estimator::parse("C[1,2]").unwrap().chosen(5),
            Some(Strategy::new(1, 2))
        );
    }
}
