//! The report's "distance to the optimum" table (docs/estimators.md):
//! for every estimator of an experiment that lists `optimal`, its
//! one-run variance, relMSE and efficiency divided by those of
//! `optimal`, all from the experiment's independent runs (nothing
//! predicted), and the pilot's share of the time of the pilot-based
//! estimators. Whole image only: the per-length split needs per-length
//! images, which only the pyramid has, and the pyramid does not ride on
//! pilot-based estimators. Also `excess-variance.png`: per pixel, the
//! one-run variance of every other estimator over that of `optimal`
//! (balance's excess variance over the optimum among them).

use std::path::{Path, PathBuf};

use anyhow::Result;
use minijinja::{context, Value};

use super::colour::{false_colour, Field, Scale};
use super::sheet::{bar_for, columns, Cell, Grid, Swatch};
use super::{fmt_num, save};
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
    Some(context! { rows => rows })
}
