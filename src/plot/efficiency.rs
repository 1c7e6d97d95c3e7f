//! The efficiency chart from `summary.json`: each estimator's
//! 1/(relMSE·T) relative to the best, a dot with its bootstrap interval
//! over the runs, labelled with the factor.

use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::charts::{axis_format, log_bounds, GUIDE};
use super::{fmt_num, palette, pe, save, Figure, SANS};
use crate::experiment::results::Summary;
use crate::experiment::Results;

/// One estimator's dot on the efficiency chart.
struct Dot {
    name: String,
    colour: RGBColor,
    /// Relative efficiency (best = 1) and its bootstrap interval.
    value: f64,
    interval: Option<(f64, f64)>,
}

/// The dots of the efficiency chart, worst first.
fn dots(s: &Summary) -> Vec<Dot> {
    let best = s
        .estimators
        .iter()
        .map(|e| e.efficiency)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let mut out: Vec<Dot> = s
        .estimators
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let runs = e
                .convergence
                .last()
                .filter(|p| p.spp == s.spp)
                .map(|p| p.runs_rel_mse.as_slice())
                .unwrap_or(&[]);
            let seed = crate::rng::hash_key(&[s.seed, crate::rng::hash_str(&e.name)]);
            let draws = super::spread::efficiency_draws(runs, &e.time.per_run_s, seed);
            Dot {
                name: e.name.clone(),
                colour: palette(k),
                value: e.relative_efficiency,
                interval: super::spread::relative_interval(&draws, best),
            }
        })
        .collect();
    out.sort_by(|a, b| a.value.total_cmp(&b.value));
    out
}

/// Two significant digits, for interval ends.
fn sig2(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return fmt_num(v);
    }
    let d = (1 - v.log10().floor() as i32).max(0) as usize;
    format!("{v:.d$}")
}

struct Efficiency<'a>(&'a Summary);

/// Width of the text column right of the efficiency chart.
const EFF_TEXT_W: u32 = 430;

impl Figure for Efficiency<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 250 + 56 * self.0.estimators.len().max(1) as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        let est = dots(s);
        let n = est.len().max(1);
        let shared = s.estimators.iter().any(|e| e.time.shared_pass);
        let pass = s
            .pyramid
            .as_ref()
            .filter(|p| !p.pass_per_run_s.is_empty())
            .map(|p| {
                (
                    p.estimator.clone(),
                    super::spread::quantile(&p.pass_per_run_s, 0.5).unwrap_or(0.0),
                )
            });
        let (w, h) = self.size();
        let (body, foot) = root.split_vertically(h - 70);
        let (plot, text) = body.split_horizontally(w - EFF_TEXT_W);
        let xr = log_bounds(
            est.iter()
                .flat_map(|d| {
                    let (lo, hi) = d.interval.unwrap_or((d.value, d.value));
                    [d.value, lo, hi]
                })
                .chain([1.0]),
            1.3,
        )
        .unwrap_or((0.1, 1.5));
        let names: Vec<String> = est.iter().map(|d| d.name.clone()).collect();
        let fx = axis_format(xr.0, xr.1);
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                format!(
                    "{}: efficiency 1/(relMSE·T) relative to the best",
                    s.experiment
                ),
                (SANS, 24),
            )
            .margin(18)
            .x_label_area_size(56)
            .y_label_area_size(150)
            .build_cartesian_2d((xr.0..xr.1).log_scale(), (0..n - 1).into_segmented())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .y_labels(n)
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .x_label_formatter(&fx)
            .x_desc("relative efficiency (log scale; best = 1)")
            .label_style((SANS, 17))
            .axis_desc_style((SANS, 18))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(pe)?;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(1.0, SegmentValue::Exact(0)), (1.0, SegmentValue::Exact(n))],
                6,
                5,
                GUIDE.stroke_width(1),
            ))
            .map_err(pe)?;
        let style = TextStyle::from((SANS, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        for (i, d) in est.iter().enumerate() {
            let c = d.colour;
            if let Some((lo, hi)) = d.interval {
                let y = SegmentValue::CenterOf(i);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(lo, y.clone()), (hi, y)],
                        c.stroke_width(3),
                    )))
                    .map_err(pe)?;
                for x in [lo, hi] {
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((x, SegmentValue::CenterOf(i)))
                                + PathElement::new(vec![(0, -9), (0, 9)], c.stroke_width(3)),
                        ))
                        .map_err(pe)?;
                }
            }
            if d.value.is_finite() && d.value > 0.0 {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (d.value, SegmentValue::CenterOf(i)),
                        8,
                        c.filled(),
                    )))
                    .map_err(pe)?;
            }
            // The factor, in the text column at the dot's height.
            let (_, py) = chart.backend_coord(&(xr.0, SegmentValue::CenterOf(i)));
            let label = if d.value >= 1.0 - 1e-12 {
                "1× (best)".to_string()
            } else if d.value.is_finite() && d.value > 0.0 {
                format!(
                    "{}× (best: {}× better)",
                    fmt_num(d.value),
                    fmt_num(1.0 / d.value)
                )
            } else {
                "no estimate".to_string()
            };
            let label = match d.interval {
                Some((lo, hi)) => format!("{label} [{}, {}]", sig2(lo), sig2(hi)),
                None => label,
            };
            text.draw(&Text::new(label, (6, py), style.clone()))
                .map_err(pe)?;
        }
        let first = format!(
            "Dots: 1/(relMSE·T) over the best, T = median time of one run. Bars and [ ]: {:.0} % bootstrap intervals over the {} runs (pairs (relMSE_r, T_r) resampled).",
            100.0 * super::spread::COVERAGE,
            s.runs
        );
        let mut note = String::new();
        if let Some((owner, t)) = pass {
            note.push_str(&format!(
                "'{owner}' is timed alone: the strategy pyramid rode on a separate pass of the same seed ({} s per run), not counted here.",
                fmt_num(t)
            ));
        } else if shared {
            note.push_str("The time of the pyramid's owner includes the pyramid accumulation (a store written before it was timed apart).");
        }
        let grey = TextStyle::from((SANS, 15).into_font()).color(&RGBColor(60, 60, 60));
        foot.draw(&Text::new(first, (18, 14), grey.clone()))
            .map_err(pe)?;
        foot.draw(&Text::new(note, (18, 38), grey)).map_err(pe)?;
        Ok(())
    }
}

pub fn efficiency(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "efficiency", &Efficiency(&res.summary))
}
