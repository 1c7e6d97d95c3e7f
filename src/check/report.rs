//! The outcome of `check`: groups and their Šidák levels, one row per
//! (subject, test, scope), the z-scores for the histogram and Q–Q plot,
//! the table printed by `mislab check` and `check.json`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Deserializer, Serialize};

use crate::experiment::results::nullable;

use super::data::CheckInput;
use super::detect;
use super::suite::{TailFigure, DOMINATED_WARN, FRACTION_WARN};
use super::{CheckConfig, Scope, Test, Unit};
use crate::stats::sidak;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Pass,
    Fail,
    Warn,
    /// Passed, but its smallest detectable bias is above
    /// `CheckConfig::max_mdb`: the pass rules out too little to count.
    #[serde(rename = "not_tested")]
    NotTested,
}

impl Status {
    pub fn label(&self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Fail => "FAIL",
            Status::Warn => "warn",
            Status::NotTested => "not tested",
        }
    }
}

/// A family of p-values with its per-test level.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Group {
    pub test: Test,
    pub scope: Scope,
    /// Number of p-values.
    pub m: usize,
    /// Šidák level 1 − (1 − α/G)^(1/m).
    #[serde(deserialize_with = "nullable::f64")]
    pub level: f64,
}

/// One line of the table.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Estimator, strategy, "length n=…" or "reference (…)".
    pub subject: String,
    pub test: String,
    pub scope: String,
    /// t of the worst unit (smallest p); for test 4 the largest one-run fraction.
    #[serde(deserialize_with = "nullable::f64")]
    pub statistic: f64,
    /// Welch–Satterthwaite dof of the worst unit (null for test 4).
    pub dof: Option<f64>,
    /// Smallest raw p of the row.
    pub p_raw: Option<f64>,
    /// That p adjusted for its family: min(1, G·(1 − (1 − p)^m)); fail iff < α.
    pub p_value: Option<f64>,
    pub status: Status,
    /// Where: the pixel (centre of the block), the channel, the pair.
    pub worst: String,
    /// Relative difference (x − y)/|y| of the worst unit (y the reference side).
    pub rel_diff: Option<f64>,
    /// p-values in the row.
    pub units: usize,
    /// Smallest detectable relative bias of the row (`check::power`): the
    /// least, over its units, of (q_{1−a/2} + q_{0.8})·SE/|expected| with
    /// a its group's Šidák level; None where no unit has a non-zero
    /// expected value (and for test 4).
    #[serde(default)]
    pub mdb: Option<f64>,
}

/// What `check` can say about one estimator or strategy: the smallest
/// detectable bias over every unit it takes part in (as subject, or as
/// one side of a test 2 comparison).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Detectable {
    pub name: String,
    /// "estimator" or "strategy".
    pub kind: String,
    /// None: no unit tested it (all left out by the CLT guard, or no test applies).
    pub mdb: Option<f64>,
    /// The test and scope of the unit giving `mdb` (e.g. "3 furnace image").
    pub via: String,
    /// mdb ≤ `max_mdb`; otherwise "not tested", never "passed".
    pub tested: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TailRow {
    pub estimator: String,
    #[serde(deserialize_with = "nullable::f64")]
    pub max_fraction: f64,
    pub worst_pixel: (u32, u32),
    #[serde(deserialize_with = "nullable::f64")]
    pub dominated_share: f64,
    pub nonfinite: u64,
}

/// Everything `check` found; `check.json` (`Report::write`, read back by
/// `Report::read`: missing fields read as empty, NaN/Inf, which JSON
/// writes as null, read back as NaN).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Report {
    pub experiment: String,
    pub scene: String,
    pub pass: bool,
    #[serde(deserialize_with = "nullable::f64")]
    pub alpha: f64,
    /// Block side k of the block-scope tests.
    pub block: u32,
    pub groups: Vec<Group>,
    pub rows: Vec<Row>,
    pub tails: Vec<TailRow>,
    pub notes: Vec<String>,
    /// Test 1 block z-scores per estimator: Φ⁻¹ of the Welch p-value,
    /// signed like m − I*, N(0,1) under the null.
    #[serde(deserialize_with = "nullable_lists")]
    pub z_scores: BTreeMap<String, Vec<f64>>,
    pub z_layout: String,
    /// CLT guard threshold on the relative standard error.
    #[serde(default)]
    pub max_rel_se: f64,
    /// Per (test, scope, subject): pixel-channel comparisons the CLT guard
    /// left out and those tested.
    #[serde(default)]
    pub left_out: Vec<LeftOut>,
    /// Test 1 blocks `[x, y, w, h]` of each estimator where the guard left
    /// at least one channel out (the bias maps hatch them).
    #[serde(default)]
    pub guard_blocks: BTreeMap<String, Vec<[u32; 4]>>,
    /// Threshold on the smallest detectable bias (`CheckConfig::max_mdb`).
    #[serde(default)]
    pub max_mdb: f64,
    /// Per estimator and strategy, the smallest detectable bias.
    #[serde(default)]
    pub detectable: Vec<Detectable>,
    /// The one-line verdict: PASS/FAIL, the smallest detectable biases,
    /// what was not tested and what the CLT guard left out.
    #[serde(default)]
    pub headline: String,
}

/// What the CLT guard left out of one (test, scope, subject).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LeftOut {
    pub test: String,
    pub scope: String,
    pub subject: String,
    pub left_out: usize,
    pub tested: usize,
}

const CHANNELS: [&str; 3] = ["R", "G", "B"];

pub(super) fn build(
    input: &CheckInput,
    config: &CheckConfig,
    k: u32,
    units: Vec<Unit>,
    tails: Vec<TailFigure>,
    notes: Vec<String>,
    left_out: &[super::LeftOutUnit],
) -> Report {
    let alpha = config.alpha;
    let mut counts: BTreeMap<(Test, Scope), usize> = BTreeMap::new();
    for u in &units {
        *counts.entry((u.test, u.scope)).or_default() += 1;
    }
    let g = counts.len().max(1);
    let groups: Vec<Group> = counts
        .iter()
        .map(|(&(test, scope), &m)| Group {
            test,
            scope,
            m,
            level: sidak::level(alpha / g as f64, m),
        })
        .collect();
    let unit_mdb = detect::unit_detectable_bias(&units, &groups);
    // rows: (test, scope, subject) in first-appearance order of subjects
    let mut order: Vec<(Test, Scope, String)> = Vec::new();
    let mut worst: BTreeMap<(Test, Scope, String), (&Unit, usize)> = BTreeMap::new();
    let mut row_mdb: BTreeMap<(Test, Scope, String), f64> = BTreeMap::new();
    for (u, d) in units.iter().zip(&unit_mdb) {
        let key = (u.test, u.scope, u.subject.clone());
        if let Some(d) = d {
            let e = row_mdb.entry(key.clone()).or_insert(f64::INFINITY);
            *e = e.min(*d);
        }
        match worst.get_mut(&key) {
            Some((w, n)) => {
                *n += 1;
                if u.result.p < w.result.p {
                    *w = u;
                }
            }
            None => {
                order.push(key.clone());
                worst.insert(key, (u, 1));
            }
        }
    }
    order.sort_by(|a, b| {
        (a.0, &a.2, a.1)
            .cmp(&(b.0, &b.2, b.1))
            .then(std::cmp::Ordering::Equal)
    });
    let mut rows = Vec::new();
    let mut pass = true;
    for key in &order {
        let (u, n) = worst[key];
        let m = counts[&(u.test, u.scope)];
        let p_adj = (g as f64 * sidak::adjust(u.result.p, m)).min(1.0);
        let ok = p_adj >= alpha;
        pass &= ok;
        let (x, y) = u.block.centre();
        let mut where_ = match u.scope {
            Scope::Image => format!("image, {}", CHANNELS[u.channel]),
            Scope::Block => format!(
                "({x},{y}) {}x{}, {}",
                u.block.w, u.block.h, CHANNELS[u.channel]
            ),
        };
        if !u.label.is_empty() {
            where_ = format!("{}: {where_}", u.label);
        }
        let mdb = row_mdb.get(key).copied();
        let status = match (ok, mdb) {
            (false, _) => Status::Fail,
            (true, Some(d)) if d > config.max_mdb => Status::NotTested,
            _ => Status::Pass,
        };
        rows.push(Row {
            subject: key.2.clone(),
            test: u.test.label().into(),
            scope: match u.scope {
                Scope::Image => "image".into(),
                Scope::Block => format!("{k}x{k}"),
            },
            statistic: u.result.t,
            dof: Some(u.result.dof),
            p_raw: Some(u.result.p),
            p_value: Some(p_adj),
            status,
            worst: where_,
            rel_diff: (u.expected != 0.0).then(|| u.result.diff / u.expected.abs()),
            units: n,
            mdb,
        });
    }
    let mut tail_rows = Vec::new();
    for t in &tails {
        let heavy = t.dominated > DOMINATED_WARN;
        let status = if t.nonfinite > 0 {
            pass = false;
            Status::Fail
        } else if heavy {
            Status::Warn
        } else {
            Status::Pass
        };
        let mut worst = format!(
            "({},{}); {:.1}% of lit pixels > {FRACTION_WARN}",
            t.worst.0,
            t.worst.1,
            100.0 * t.dominated
        );
        if t.nonfinite > 0 {
            worst = format!("{} NaN/Inf contributions dropped; {worst}", t.nonfinite);
        }
        rows.push(Row {
            subject: t.estimator.clone(),
            test: "4 tails".into(),
            scope: "pixel".into(),
            statistic: t.max_fraction,
            dof: None,
            p_raw: None,
            p_value: None,
            status,
            worst,
            rel_diff: None,
            units: 0,
            mdb: None,
        });
        tail_rows.push(TailRow {
            estimator: t.estimator.clone(),
            max_fraction: t.max_fraction,
            worst_pixel: t.worst,
            dominated_share: t.dominated,
            nonfinite: t.nonfinite,
        });
    }
    let mut z_scores: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for u in units
        .iter()
        .filter(|u| u.test == Test::Reference && u.scope == Scope::Block)
    {
        z_scores
            .entry(u.subject.clone())
            .or_default()
            .push(u.result.z);
    }
    let scope_label = |s: Scope| match s {
        Scope::Image => "image".to_string(),
        Scope::Block => format!("{k}x{k}"),
    };
    let mut tally: BTreeMap<(Test, Scope, String), (usize, usize)> = BTreeMap::new();
    for (t, s, subject, _) in left_out {
        tally.entry((*t, *s, subject.clone())).or_default().0 += 1;
    }
    for u in &units {
        tally
            .entry((u.test, u.scope, u.subject.clone()))
            .or_default()
            .1 += 1;
    }
    let mut guard_blocks: BTreeMap<String, Vec<[u32; 4]>> = BTreeMap::new();
    for (t, s, subject, b) in left_out {
        if *t == Test::Reference && *s == Scope::Block {
            let list = guard_blocks.entry(subject.clone()).or_default();
            let r = [b.x, b.y, b.w, b.h];
            if list.last() != Some(&r) {
                list.push(r);
            }
        }
    }
    let detectable = detect::detectables(input, config, &units, &unit_mdb, k);
    let left_out_rows: Vec<LeftOut> = tally
        .into_iter()
        .map(|((t, s, subject), (out, tested))| LeftOut {
            test: t.label().into(),
            scope: scope_label(s),
            subject,
            left_out: out,
            tested,
        })
        .collect();
    let failed = rows.iter().filter(|r| r.status == Status::Fail).count();
    let headline = detect::headline(
        pass,
        failed,
        rows.len(),
        &detectable,
        &left_out_rows,
        config,
    );
    Report {
        max_mdb: config.max_mdb,
        detectable,
        headline,
        max_rel_se: config.max_rel_se,
        left_out: left_out_rows,
        guard_blocks,
        experiment: input.experiment.clone(),
        scene: input.scene.clone(),
        pass,
        alpha,
        block: k,
        groups,
        rows,
        tails: tail_rows,
        notes,
        z_scores,
        z_layout: format!(
            "test 1, {k}x{k} blocks in row-major order, channels R,G,B within a block; \
             blocks with nothing to test (black, zero variance on both sides) are left out"
        ),
    }
}

fn fmt_p(p: Option<f64>) -> String {
    match p {
        None => "-".into(),
        Some(0.0) => "0".into(),
        Some(p) if p < 1e-3 => format!("{p:.1e}"),
        Some(p) => format!("{p:.3}"),
    }
}

impl Report {
    /// Rows that failed.
    pub fn failures(&self) -> Vec<&Row> {
        self.rows
            .iter()
            .filter(|r| r.status == Status::Fail)
            .collect()
    }

    /// The smallest family-adjusted p-value of the rows of `test` (e.g.
    /// "1 reference"), scope "image" or any block scope.
    pub fn min_p(&self, test: &str, image_scope: bool) -> Option<f64> {
        self.rows
            .iter()
            .filter(|r| r.test == test && (r.scope == "image") == image_scope)
            .filter_map(|r| r.p_value)
            .min_by(|a, b| a.total_cmp(b))
    }

    /// The table printed by `mislab check`.
    pub fn table(&self) -> String {
        let head = [
            "estimator / strategy".to_string(),
            "test".into(),
            "scope".into(),
            "statistic".into(),
            "p (adj.)".into(),
            "MDB".into(),
            "result".into(),
            "worst".into(),
        ];
        let mut lines: Vec<[String; 8]> = vec![head];
        for r in &self.rows {
            let stat = match r.dof {
                Some(d) if d.is_finite() => format!("t={:.2} (ν={:.0})", r.statistic, d),
                Some(_) => format!("t={:.2}", r.statistic),
                None => format!("max frac {:.2}", r.statistic),
            };
            lines.push([
                r.subject.clone(),
                r.test.clone(),
                r.scope.clone(),
                stat,
                fmt_p(r.p_value),
                r.mdb.map_or("-".into(), detect::percent),
                r.status.label().into(),
                r.worst.clone(),
            ]);
        }
        let mut width = [0usize; 8];
        for l in &lines {
            for (c, s) in l.iter().enumerate() {
                width[c] = width[c].max(s.chars().count());
            }
        }
        let mut out = String::new();
        for l in &lines {
            let mut line = String::new();
            for (c, s) in l.iter().enumerate() {
                let pad = width[c] - s.chars().count();
                line.push_str(s);
                if c + 1 < l.len() {
                    line.push_str(&" ".repeat(pad + 2));
                }
            }
            let _ = writeln!(out, "{}", line.trim_end());
        }
        for g in &self.groups {
            let _ = writeln!(
                out,
                "group test {} / {:?}: {} p-values, Šidák level {:.2e}",
                g.test.label(),
                g.scope,
                g.m,
                g.level
            );
        }
        for n in &self.notes {
            let _ = writeln!(out, "note: {n}");
        }
        let _ = writeln!(
            out,
            "MDB: smallest relative bias a row's test detects with power 0.8 at its level; \
             a passing row or subject above {} is \"not tested\" ({}x{} blocks)",
            detect::percent(self.max_mdb),
            self.block,
            self.block
        );
        let _ = writeln!(out, "{}", self.headline);
        out
    }
}

impl Report {
    /// Writes the report as JSON (atomically).
    pub fn write(&self, path: &std::path::Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        crate::image::write_bytes_atomically(path, text.as_bytes())
    }

    /// Reads `dir/check.json`, None when there is none; a corrupt file is
    /// an error naming it with line and column.
    pub fn read(dir: &std::path::Path) -> anyhow::Result<Option<Report>> {
        let path = dir.join("check.json");
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path)
            .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
        serde_json::from_str(&text).map(Some).map_err(|e| {
            anyhow::anyhow!(
                "{}:{}:{}: corrupt check file: {e}",
                path.display(),
                e.line(),
                e.column()
            )
        })
    }
}

/// Lists of figures by name, null read as NaN (`experiment::results::nullable`).
fn nullable_lists<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, Vec<f64>>, D::Error> {
    let m = BTreeMap::<String, Vec<Option<f64>>>::deserialize(d)?;
    Ok(m.into_iter()
        .map(|(k, v)| (k, v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()))
        .collect())
}
