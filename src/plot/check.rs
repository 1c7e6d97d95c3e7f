//! Check diagnostics: `check.json` (written by `mislab check`) holds
//! `"z_scores": {"<estimator>": [f64, ...]}`, per-pixel z-scores that are
//! N(0, 1) for an unbiased estimator. Drawn as a histogram against the
//! N(0, 1) density and as a normal Q–Q plot. Absent file: no charts.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal};

use super::{palette, pe, save, Figure, SANS};
use crate::experiment::Results;

/// The parts of `check.json` the plots use, estimators sorted by name.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckData {
    pub z_scores: Vec<(String, Vec<f64>)>,
}

/// Reads `dir/check.json` if present. A file that is not JSON, or whose
/// `z_scores` is not an object of number arrays, is an error naming it;
/// a file without `z_scores` gives no data.
pub fn read_check(dir: &Path) -> Result<Option<CheckData>> {
    let path = dir.join("check.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        anyhow!(
            "{}:{}:{}: corrupt check file: {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })?;
    let Some(z) = v.get("z_scores") else {
        return Ok(None);
    };
    let obj = z
        .as_object()
        .ok_or_else(|| anyhow!("{}: \"z_scores\" is not an object", path.display()))?;
    let mut out = Vec::new();
    for (name, arr) in obj {
        let arr = arr
            .as_array()
            .ok_or_else(|| anyhow!("{}: z_scores.{name} is not an array", path.display()))?;
        // serde_json writes NaN/Inf as null: skip those.
        let zs: Vec<f64> = arr
            .iter()
            .filter_map(|x| x.as_f64())
            .filter(|x| x.is_finite())
            .collect();
        out.push((name.clone(), zs));
    }
    Ok(Some(CheckData { z_scores: out }))
}

/// N(0,1) density φ(z) = exp(−z²/2) / √(2π).
fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

const RANGE: f64 = 5.0;
const BIN: f64 = 0.25;

struct Histograms<'a>(&'a CheckData, &'a str);

impl Histograms<'_> {
    fn grid(&self) -> (usize, usize) {
        let n = self.0.z_scores.len().max(1);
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
                &format!("{}: per-pixel z-scores against N(0,1)", self.1),
                (SANS, 24),
            )
            .map_err(pe)?;
        let (rows, cols) = self.grid();
        let areas = root.split_evenly((rows, cols));
        let nbins = (2.0 * RANGE / BIN).round() as usize;
        for (k, (name, zs)) in self.0.z_scores.iter().enumerate() {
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
            let dens: Vec<f64> = counts.iter().map(|&c| c as f64 / (n * BIN)).collect();
            let ymax = dens.iter().copied().fold(0.45, f64::max) * 1.1;
            let mean = zs.iter().sum::<f64>() / n;
            let sd =
                (zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
            let mut chart = ChartBuilder::on(&areas[k])
                .caption(
                    format!("{name}: mean {mean:.2}, sd {sd:.2}, |z|>{RANGE}: {outside}"),
                    (SANS, 17),
                )
                .margin(10)
                .x_label_area_size(46)
                .y_label_area_size(60)
                .build_cartesian_2d(-RANGE..RANGE, 0.0..ymax)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc("z (bias / standard error)")
                .y_desc("density")
                .label_style((SANS, 15))
                .x_label_formatter(&|v| super::fmt_num(*v))
                .y_label_formatter(&|v| super::fmt_num(*v))
                .light_line_style(RGBColor(242, 242, 242))
                .axis_desc_style((SANS, 16))
                .draw()
                .map_err(pe)?;
            let c = palette(k);
            chart
                .draw_series(dens.iter().enumerate().map(|(b, &d)| {
                    let x = -RANGE + b as f64 * BIN;
                    Rectangle::new([(x, 0.0), (x + BIN, d)], c.mix(0.6).filled())
                }))
                .map_err(pe)?;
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

struct QQ<'a>(&'a CheckData, &'a str);

impl Figure for QQ<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 860)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let normal = Normal::standard();
        let lim = 6.0;
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{}: normal Q–Q plot of z-scores", self.1),
                (SANS, 24),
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
        for (k, (name, zs)) in self.0.z_scores.iter().enumerate() {
            let mut v = zs.clone();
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
            let c = palette(k);
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(pe)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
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
    let name = &res.summary.experiment;
    let mut files = save(plots, "zscore-hist", &Histograms(c, name))?;
    files.extend(save(plots, "zscore-qq", &QQ(c, name))?);
    Ok(files)
}
