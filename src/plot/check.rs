//! Check diagnostics from `check.json` (written by `mislab check`,
//! `check::Report`): the test 1 block z-scores per estimator, N(0, 1) for
//! an unbiased estimator, drawn as a histogram against the N(0, 1) density
//! (a strip of points below [`MIN_DENSITY_N`] values) and as a normal Q–Q
//! plot; the verdict rows, the CLT guard's left-out counts and blocks for
//! the report and the bias maps. Absent file: no charts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;
use statrs::distribution::{ContinuousCDF, Normal};

use super::{pe, save, Figure, SANS};
use crate::check::report::LeftOut;
use crate::check::Report;
use crate::experiment::Results;

/// Fewer values than this are drawn as points, not as a density.
pub const MIN_DENSITY_N: usize = 30;

/// One verdict row of `check.json` (`check::Row`, the fields shown).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct CheckRow {
    pub subject: String,
    pub test: String,
    pub scope: String,
    pub status: String,
    pub p_value: Option<f64>,
    pub worst: String,
}

/// The parts of `check.json` the plots and the report use (every field
/// optional, so that older files still draw what they have).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct CheckData {
    pub pass: Option<bool>,
    pub alpha: f64,
    /// Block side k of test 1 and 2's block scope.
    pub block: u32,
    pub max_rel_se: f64,
    pub rows: Vec<CheckRow>,
    pub left_out: Vec<LeftOut>,
    /// Per estimator, test 1 blocks [x, y, w, h] the CLT guard left out.
    pub guard_blocks: BTreeMap<String, Vec<[u32; 4]>>,
    /// Test 1 block z-scores per estimator (serde_json writes NaN as null).
    pub z_scores: BTreeMap<String, Vec<f64>>,
    pub notes: Vec<String>,
}

impl CheckData {
    /// The verdict of `estimator` over its test 1 rows (None: not tested).
    pub fn verdict(&self, estimator: &str) -> Option<bool> {
        let rows: Vec<&CheckRow> = self
            .rows
            .iter()
            .filter(|r| r.subject == estimator && r.test.starts_with('1'))
            .collect();
        (!rows.is_empty()).then(|| rows.iter().all(|r| r.status != "fail"))
    }
    /// Whether pixel (x, y) lies in a test 1 block of `estimator` that the
    /// CLT guard left out.
    pub fn guarded(&self, estimator: &str) -> impl Fn(u32, u32) -> bool + '_ {
        let blocks = self.guard_blocks.get(estimator);
        move |x, y| {
            blocks.is_some_and(|b| {
                b.iter()
                    .any(|&[bx, by, w, h]| x >= bx && x < bx + w && y >= by && y < by + h)
            })
        }
    }
}

/// Reads `dir/check.json` if present, through the store's one typed
/// reader (`check::Report::read`; a corrupt file is an error naming it),
/// keeping the fields the charts and the report use. Non-finite z-scores
/// (stored as null) are left out.
pub fn read_check(dir: &Path) -> Result<Option<CheckData>> {
    let Some(r) = Report::read(dir)? else {
        return Ok(None);
    };
    let word = |v: serde_json::Value| v.as_str().map(str::to_owned).unwrap_or_default();
    let rows = r
        .rows
        .into_iter()
        .map(|row| CheckRow {
            status: word(serde_json::to_value(row.status).unwrap_or_default()),
            subject: row.subject,
            test: row.test,
            scope: row.scope,
            p_value: row.p_value,
            worst: row.worst,
        })
        .collect();
    let z_scores = r
        .z_scores
        .into_iter()
        .map(|(name, zs)| (name, zs.into_iter().filter(|x| x.is_finite()).collect()))
        .collect();
    Ok(Some(CheckData {
        pass: Some(r.pass),
        alpha: r.alpha,
        block: r.block,
        max_rel_se: r.max_rel_se,
        rows,
        left_out: r.left_out,
        guard_blocks: r.guard_blocks,
        z_scores,
        notes: r.notes,
    }))
}

/// N(0,1) density φ(z) = exp(−z²/2) / √(2π).
fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

const RANGE: f64 = 5.0;
const BIN: f64 = 0.25;

/// The z-scores to draw, in the spec's order, with each one's colour.
fn series<'a>(c: &'a CheckData, res: &Results) -> Vec<(&'a str, &'a [f64], RGBColor)> {
    let s = &res.summary;
    let mut out: Vec<_> = c
        .z_scores
        .iter()
        .map(|(n, z)| (n.as_str(), z.as_slice(), super::estimator_colour(s, n)))
        .collect();
    let rank = |n: &str| {
        s.estimators
            .iter()
            .position(|e| e.name == n)
            .unwrap_or(usize::MAX)
    };
    out.sort_by_key(|(n, ..)| rank(n));
    out
}

/// What the z-scores are, for titles.
fn what(c: &CheckData) -> String {
    format!(
        "test 1 z-scores of {k}×{k} blocks × channels (those the CLT guard kept)",
        k = c.block
    )
}

struct Histograms<'a> {
    check: &'a CheckData,
    res: &'a Results,
}

impl Histograms<'_> {
    fn grid(&self) -> (usize, usize) {
        let n = self.check.z_scores.len().max(1);
        let cols = n.min(3);
        (n.div_ceil(cols), cols)
    }
}

impl Figure for Histograms<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        (460 * cols as u32 + 40, 60 + 380 * rows as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let root = root
            .titled(
                &format!(
                    "{}: {} against N(0,1)",
                    self.res.summary.experiment,
                    what(self.check)
                ),
                (SANS, 22),
            )
            .map_err(pe)?;
        let (rows, cols) = self.grid();
        let areas = root.split_evenly((rows, cols));
        let nbins = (2.0 * RANGE / BIN).round() as usize;
        for (k, (name, zs, c)) in series(self.check, self.res).into_iter().enumerate() {
            let mut counts = vec![0usize; nbins];
            let mut outside = 0usize;
            for &z in zs {
                let b = ((z + RANGE) / BIN).floor();
                if b >= 0.0 && (b as usize) < nbins {
                    counts[b as usize] += 1;
                } else {
                    outside += 1;
                }
            }
            let n = zs.len().max(1) as f64;
            let dense = zs.len() >= MIN_DENSITY_N;
            let dens: Vec<f64> = counts.iter().map(|&c| c as f64 / (n * BIN)).collect();
            let ymax = if dense {
                dens.iter().copied().fold(0.45, f64::max) * 1.1
            } else {
                0.45
            };
            let mean = zs.iter().sum::<f64>() / n;
            let sd =
                (zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
            let caption = if dense {
                format!(
                    "{name}: n = {}, mean {mean:.2}, sd {sd:.2}, |z|>{RANGE}: {outside}",
                    zs.len()
                )
            } else {
                format!("{name}: n = {} (too few for a density: points)", zs.len())
            };
            let mut chart = ChartBuilder::on(&areas[k])
                .caption(caption, (SANS, 16))
                .margin(10)
                .x_label_area_size(46)
                .y_label_area_size(60)
                .build_cartesian_2d(-RANGE..RANGE, 0.0..ymax)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc("z (Φ⁻¹ of the block's Welch p, signed)")
                .y_desc("density")
                .label_style((SANS, 15))
                .x_label_formatter(&|v| super::fmt_num(*v))
                .y_label_formatter(&|v| super::fmt_num(*v))
                .light_line_style(RGBColor(242, 242, 242))
                .axis_desc_style((SANS, 15))
                .draw()
                .map_err(pe)?;
            if dense {
                chart
                    .draw_series(dens.iter().enumerate().map(|(b, &d)| {
                        let x = -RANGE + b as f64 * BIN;
                        Rectangle::new([(x, 0.0), (x + BIN, d)], c.mix(0.6).filled())
                    }))
                    .map_err(pe)?;
            } else {
                // A rug: one tick per value, stacked where they coincide.
                chart
                    .draw_series(zs.iter().enumerate().map(|(i, &z)| {
                        let y = 0.02 + 0.012 * (i % 3) as f64;
                        Circle::new((z.clamp(-RANGE, RANGE), y), 5, c.filled())
                    }))
                    .map_err(pe)?;
            }
            chart
                .draw_series(LineSeries::new(
                    (0..=200).map(|i| {
                        let z = -RANGE + 2.0 * RANGE * i as f64 / 200.0;
                        (z, phi(z))
                    }),
                    BLACK.stroke_width(2),
                ))
                .map_err(pe)?;
        }
        Ok(())
    }
}

struct QQ<'a> {
    check: &'a CheckData,
    res: &'a Results,
}

impl Figure for QQ<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 900)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let normal = Normal::standard();
        let lim = 6.0;
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: normal Q–Q plot, {}",
                    self.res.summary.experiment,
                    what(self.check)
                ),
                (SANS, 19),
            )
            .margin(18)
            .x_label_area_size(56)
            .y_label_area_size(70)
            .build_cartesian_2d(-4.0..4.0, -lim..lim)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("N(0,1) quantile")
            .y_desc("sample quantile of z (clamped to ±6)")
            .label_style((SANS, 16))
            .axis_desc_style((SANS, 18))
            .x_label_formatter(&|v| super::fmt_num(*v))
            .y_label_formatter(&|v| super::fmt_num(*v))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(pe)?;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(-4.0, -4.0), (4.0, 4.0)],
                9,
                7,
                BLACK.stroke_width(2),
            ))
            .map_err(pe)?
            .label("y = x")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
        for (name, zs, c) in series(self.check, self.res) {
            let mut v = zs.to_vec();
            v.sort_by(f64::total_cmp);
            let n = v.len();
            if n == 0 {
                continue;
            }
            // At most ~1500 points per curve, always including both ends.
            let step = n.div_ceil(1500).max(1);
            let pts: Vec<(f64, f64)> = (0..n)
                .filter(|i| i % step == 0 || *i == n - 1)
                .map(|i| {
                    let q = normal.inverse_cdf((i as f64 + 0.5) / n as f64);
                    (q, v[i].clamp(-lim, lim))
                })
                .collect();
            let label = format!("{name} (n = {n})");
            if n >= MIN_DENSITY_N {
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(pe)?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                    });
            } else {
                chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, 5, c.filled())))
                    .map_err(pe)?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 12, y), 5, c.filled()));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((SANS, 16))
            .draw()
            .map_err(pe)?;
        Ok(())
    }
}

pub fn charts(res: &Results, c: &CheckData, plots: &Path) -> Result<Vec<PathBuf>> {
    let mut files = save(plots, "zscore-hist", &Histograms { check: c, res })?;
    files.extend(save(plots, "zscore-qq", &QQ { check: c, res })?);
    Ok(files)
}
