//! The report's "distance to the optimum" table (docs/estimators.md):
//! for every estimator of an experiment that lists `optimal`, its
//! one-run variance, relMSE and efficiency divided by those of
//! `optimal`, all from the experiment's independent runs (nothing
//! predicted), and the pilot's share of the time of the pilot-based
//! estimators; and per path length n the variance of each estimator's
//! length-n image over optimal's (`summary.optimum`, from every
//! estimator's per-length images), as a table and as
//! `optimum-by-length.{png,svg}` (one line per combination of all
//! strategies, log y). Also
//! `excess-variance.png`: per pixel, the one-run variance of every other
//! estimator over that of `optimal` (balance's excess variance over the
//! optimum among them).

use std::path::{Path, PathBuf};

use anyhow::Result;
use minijinja::{context, Value};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::colour::{false_colour, Field, Scale};
use super::sheet::{bar_for, columns, Cell, Grid, Swatch};
use super::{fmt_num, palette, pe, save, Figure, SANS};
use crate::experiment::results::Summary;
use crate::experiment::Results;

/// Writes `excess-variance.png` when the experiment has `optimal`.
pub(super) fn excess_map(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let s = &res.summary;
    if !s.estimators.iter().any(|e| e.name == "optimal") {
        return Ok(Vec::new());
    }
    let opt = Field::channel_mean(&res.estimator_image("optimal", "variance")?);
    let others: Vec<_> = s
        .estimators
        .iter()
        .filter(|e| e.name != "optimal")
        .collect();
    let scale = Scale::Log { lo: 0.1, hi: 10.0 };
    let per_row = columns(others.len());
    let mut cells = Vec::new();
    for (k, e) in others.iter().enumerate() {
        let v = Field::channel_mean(&res.estimator_image(&e.name, "variance")?);
        let ratio = v.zip(&opt, |a, b| if b > 0.0 { a / b } else { f64::NAN });
        let (w, h, rgb) = false_colour(&ratio, scale, 256);
        cells.push(Cell {
            x: (k % per_row) as f64,
            row: k / per_row,
            labels: vec![
                e.name.clone(),
                format!(
                    "image: {}",
                    fmt_num(
                        e.variance_mean
                            / s.estimators
                                .iter()
                                .find(|o| o.name == "optimal")
                                .map_or(f64::NAN, |o| o.variance_mean)
                    )
                ),
            ],
            w,
            h,
            rgb,
            impossible: false,
        });
    }
    let grid = Grid {
        title: format!("{}: per-pixel variance over that of optimal", s.experiment),
        subtitle: format!("{} runs × {} spp, one-run variances, mean over channels", s.runs, s.spp),
        row_labels: vec![],
        cells,
        bar: Some(bar_for(scale, "variance / optimal's (log)")),
        legend: vec![Swatch::no_data("no value (optimal's variance 0)")],
        note: "Above 1: the estimator leaves variance that optimal MIS removes; both from independent runs.".into(),
    };
    save(plots, "excess-variance", &grid)
}

/// The table's context, None when the experiment has no `optimal`.
pub(super) fn context(s: &Summary) -> Option<Value> {
    let opt = s.estimators.iter().find(|e| e.name == "optimal")?;
    let rows: Vec<Value> = s
        .estimators
        .iter()
        .map(|e| {
            let pilot = e.pilot.as_ref();
            context! {
                name => e.name,
                variance => fmt_num(e.variance_mean / opt.variance_mean),
                rel_mse => fmt_num(e.rel_mse / opt.rel_mse),
                efficiency => fmt_num(e.efficiency / opt.efficiency),
                pilot_share => pilot.map(|p| format!("{:.0} %", 100.0 * p.share)).unwrap_or("–".into()),
                solved => pilot.map(|p| format!("{:.0} %", 100.0 * p.solved_fraction)).unwrap_or("–".into()),
            }
        })
        .collect();
    let lengths: Vec<u32> = opt.lengths.iter().map(|l| l.n).collect();
    let fmt = |x: Option<f64>| x.map(fmt_num).unwrap_or("–".into());
    let per_length: Vec<Value> = (s.optimum.iter().flatten())
        .map(|r| {
            let cells: Vec<String> = (lengths.iter())
                .map(|&n| {
                    fmt(r
                        .per_length
                        .iter()
                        .find(|l| l.n == n)
                        .and_then(|l| l.variance))
                })
                .collect();
            context! { name => r.name, image => fmt(r.variance), cells => cells }
        })
        .collect();
    Some(context! { rows => rows, lengths => lengths, per_length => per_length })
}

/// `optimum-by-length`: per estimator, the variance of its length-n image
/// over optimal's against n (log y), the whole image's ratio in the legend.
struct ByLength<'a>(&'a Summary);

impl Figure for ByLength<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 640)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        // the combinations of all strategies (the heuristics, the other
        // pilot-based rules): single strategies and families estimate
        // other per-length images and would only stretch the axis
        let rows: Vec<_> = (s.optimum.iter().flatten())
            .filter(|r| r.name != crate::experiment::optimum::OPTIMUM)
            .filter(|r| {
                crate::transport::Estimator::parse(&r.name).is_ok_and(|e| e.rule().is_some())
            })
            .collect();
        let pts = |r: &crate::experiment::optimum::OptimumRow| -> Vec<(f64, f64)> {
            (r.per_length.iter())
                .filter_map(|l| l.variance.filter(|v| *v > 0.0).map(|v| (l.n as f64, v)))
                .collect()
        };
        let all: Vec<(f64, f64)> = rows.iter().flat_map(|r| pts(r)).collect();
        let (lo, hi) = all
            .iter()
            .fold((1.0f64, 1.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (x0, x1) = all
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        if all.is_empty() {
            return Ok(());
        }
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: variance over that of optimal, per path length",
                    s.experiment
                ),
                (SANS, 22),
            )
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d((x0 - 0.3)..(x1 + 0.3), ((lo / 1.2)..(hi * 1.2)).log_scale())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_labels((x1 - x0) as usize + 1)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.2}"))
            .x_desc("path length n (vertices)")
            .y_desc("one-run variance / optimal's (log); dashed: 1")
            .label_style((SANS, 16))
            .axis_desc_style((SANS, 18))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(pe)?;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0 - 0.3, 1.0), (x1 + 0.3, 1.0)],
                9,
                7,
                RGBColor(90, 90, 90).stroke_width(2),
            ))
            .map_err(pe)?;
        for (k, r) in rows.iter().enumerate() {
            let col = palette(k);
            let p = pts(r);
            chart
                .draw_series(LineSeries::new(p.clone(), col.stroke_width(2)))
                .map_err(pe)?
                .label(format!(
                    "{} (image {})",
                    r.name,
                    r.variance.map(fmt_num).unwrap_or("–".into())
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3))
                });
            chart
                .draw_series(p.into_iter().map(|q| Circle::new(q, 4, col.filled())))
                .map_err(pe)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((SANS, 15))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(pe)?;
        Ok(())
    }
}

/// Writes `optimum-by-length` when the summary has per-length ratios.
pub(super) fn by_length(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let has = (res.summary.optimum.iter().flatten()).any(|r| !r.per_length.is_empty());
    if !has {
        return Ok(Vec::new());
    }
    save(plots, "optimum-by-length", &ByLength(&res.summary))
}
