//! Line and bar charts from `summary.json`: convergence, efficiency and
//! the per-path-length variance contributions of the strategies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{decade_range, fmt_num, palette, pe, save, Figure, SANS};
use crate::experiment::results::{ConvergencePoint, Summary};
use crate::experiment::Results;

/// Size of the 2×2 convergence figure.
pub const CONVERGENCE_SIZE: (u32, u32) = (1400, 1050);

struct Convergence<'a>(&'a Summary);

/// One log-log panel: y(point) against x(point) for every estimator, and
/// a dashed line ∝ 1/x through the median of the curves' first points.
fn loglog_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Summary,
    caption: &str,
    xdesc: &str,
    ydesc: &str,
    x: fn(&ConvergencePoint) -> f64,
    y: fn(&ConvergencePoint) -> f64,
) -> Result<()> {
    let pts = |e: &crate::experiment::results::EstimatorSummary| -> Vec<(f64, f64)> {
        e.convergence
            .iter()
            .map(|p| (x(p), y(p)))
            .filter(|&(a, b)| a.is_finite() && a > 0.0 && b.is_finite() && b > 0.0)
            .collect()
    };
    let all: Vec<(f64, f64)> = s.estimators.iter().flat_map(pts).collect();
    let (Some(xr), Some(yr)) = (
        decade_range(all.iter().map(|p| p.0)),
        decade_range(all.iter().map(|p| p.1)),
    ) else {
        area.draw(&Text::new(
            format!("{caption}: no data"),
            (40, 40),
            (SANS, 20).into_font(),
        ))
        .map_err(pe)?;
        return Ok(());
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (SANS, 22))
        .margin(14)
        .x_label_area_size(56)
        .y_label_area_size(92)
        .build_cartesian_2d(
            (xr.0 / 1.15..xr.1 * 1.15).log_scale(),
            (yr.0 / 1.3..yr.1 * 1.3).log_scale(),
        )
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc(xdesc)
        .y_desc(ydesc)
        .label_style((SANS, 16))
        .axis_desc_style((SANS, 18))
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| fmt_num(*v))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(pe)?;
    for (k, e) in s.estimators.iter().enumerate() {
        let p = pts(e);
        let c = palette(k);
        chart
            .draw_series(LineSeries::new(p.clone(), c.stroke_width(2)))
            .map_err(pe)?
            .label(e.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3)));
        chart
            .draw_series(p.into_iter().map(|q| Circle::new(q, 4, c.filled())))
            .map_err(pe)?;
    }
    // Guide ∝ 1/x, a factor 2 below the lowest last point of the curves
    // (so it never hides a curve that converges at the rate 1/N).
    let lasts = s.estimators.iter().filter_map(|e| pts(e).last().copied());
    if let Some((x0, y0)) = lasts.min_by(|a, b| a.1.total_cmp(&b.1)) {
        let y0 = y0 / 2.0;
        let guide: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let gx = xr.0 * (xr.1 / xr.0).powf(k as f64 / 40.0);
                (gx, y0 * x0 / gx)
            })
            .filter(|&(_, gy)| gy >= yr.0 && gy <= yr.1)
            .collect();
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(guide, 9, 7, grey.stroke_width(2)))
            .map_err(pe)?
            .label("∝ 1/N (guide)")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((SANS, 16))
        .draw()
        .map_err(pe)?;
    Ok(())
}

impl Figure for Convergence<'_> {
    fn size(&self) -> (u32, u32) {
        CONVERGENCE_SIZE
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        let root = root
            .titled(
                &format!(
                    "{}: convergence ({} · {}×{} · mean over {} runs)",
                    s.experiment, s.scene, s.width, s.height, s.runs
                ),
                (SANS, 26),
            )
            .map_err(pe)?;
        let areas = root.split_evenly((2, 2));
        let spp = "samples per pixel N";
        let time = "time T (s, median over runs)";
        loglog_panel(
            &areas[0],
            s,
            "relMSE vs samples",
            spp,
            "relMSE",
            |p| p.spp as f64,
            |p| p.rel_mse,
        )?;
        loglog_panel(
            &areas[1],
            s,
            "relMSE vs time",
            time,
            "relMSE",
            |p| p.time_s,
            |p| p.rel_mse,
        )?;
        loglog_panel(
            &areas[2],
            s,
            "MSE vs samples",
            spp,
            "MSE (radiance²)",
            |p| p.spp as f64,
            |p| p.mse,
        )?;
        loglog_panel(
            &areas[3],
            s,
            "MSE vs time",
            time,
            "MSE (radiance²)",
            |p| p.time_s,
            |p| p.mse,
        )?;
        Ok(())
    }
}

pub fn convergence(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "convergence", &Convergence(&res.summary))
}

struct Efficiency<'a>(&'a Summary);

impl Figure for Efficiency<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 170 + 56 * self.0.estimators.len().max(1) as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        let mut est: Vec<_> = s.estimators.iter().collect();
        // Best at the top (the largest segment index).
        est.sort_by(|a, b| a.relative_efficiency.total_cmp(&b.relative_efficiency));
        let vals: Vec<f64> = est.iter().map(|e| e.relative_efficiency).collect();
        let pos: Vec<f64> = vals
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = pos.iter().copied().fold(0.0, f64::max);
        // Log axis when the factors span more than 1.5 decades.
        let log = hi > 0.0 && hi / lo > 30.0;
        let t = |v: f64| if log { v.max(1e-300).log10() } else { v };
        let (x0, x1) = if log {
            ((lo.log10().floor()), hi.max(1.0).log10().ceil() + 0.35)
        } else {
            (0.0, hi.max(1.0) * 1.22)
        };
        let n = est.len().max(1);
        let names: Vec<String> = est.iter().map(|e| e.name.clone()).collect();
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: efficiency 1/(relMSE·T) relative to the best",
                    s.experiment
                ),
                (SANS, 24),
            )
            .margin(18)
            .x_label_area_size(56)
            .y_label_area_size(200)
            .build_cartesian_2d(x0..x1, (0..n - 1).into_segmented())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n)
            .x_labels(if log {
                (x1 - x0).ceil() as usize + 1
            } else {
                8
            })
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .x_label_formatter(&|v| {
                if log {
                    fmt_num(10f64.powf(*v))
                } else {
                    fmt_num(*v)
                }
            })
            .x_desc(if log {
                "relative efficiency (log scale; best = 1)"
            } else {
                "relative efficiency (best = 1)"
            })
            .label_style((SANS, 17))
            .axis_desc_style((SANS, 18))
            .draw()
            .map_err(pe)?;
        let label = TextStyle::from((SANS, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        for (i, (e, v)) in est.iter().zip(&vals).enumerate() {
            let c = palette(
                s.estimators
                    .iter()
                    .position(|x| x.name == e.name)
                    .unwrap_or(0),
            );
            let xv = if v.is_finite() && *v > 0.0 { t(*v) } else { x0 };
            let mut bar = Rectangle::new(
                [
                    (x0, SegmentValue::Exact(i)),
                    (xv, SegmentValue::Exact(i + 1)),
                ],
                c.filled(),
            );
            bar.set_margin(8, 8, 0, 0);
            chart.draw_series(std::iter::once(bar)).map_err(pe)?;
            let text = if *v >= 1.0 - 1e-12 {
                "1× (best)".to_string()
            } else if v.is_finite() && *v > 0.0 {
                format!("{}× (best is {}× better)", fmt_num(*v), fmt_num(1.0 / v))
            } else {
                "no estimate".to_string()
            };
            let dx = (x1 - x0) * 0.01;
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (xv + dx, SegmentValue::CenterOf(i)),
                    label.clone(),
                )))
                .map_err(pe)?;
        }
        Ok(())
    }
}

pub fn efficiency(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "efficiency", &Efficiency(&res.summary))
}

struct VarianceByLength<'a>(&'a Summary);

impl Figure for VarianceByLength<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 800)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        let Some(pyr) = &s.pyramid else { return Ok(()) };
        let mut by_n: BTreeMap<i32, Vec<_>> = BTreeMap::new();
        for st in &pyr.strategies {
            by_n.entry(st.n).or_default().push(st);
        }
        let lengths: Vec<i32> = by_n.keys().copied().collect();
        let max_s = pyr
            .strategies
            .iter()
            .map(|st| st.s)
            .max()
            .unwrap_or(0)
            .max(0) as usize;
        let (left, right) = root.split_horizontally(1040);
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!(
                    "{}: share of each strategy in the variance, per path length",
                    s.experiment
                ),
                (SANS, 22),
            )
            .margin(16)
            .margin_top(24)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d((0..lengths.len().max(1) - 1).into_segmented(), 0f64..109.0)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(lengths.len().max(1))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => lengths
                    .get(*i)
                    .map(|n| format!("n = {n}"))
                    .unwrap_or_default(),
                _ => String::new(),
            })
            .y_labels(12)
            .y_label_formatter(&|v| {
                if *v <= 100.5 {
                    format!("{v:.0} %")
                } else {
                    String::new()
                }
            })
            .light_line_style(TRANSPARENT)
            .x_desc("path length (vertices n; Σ = total weighted variance, mean over pixels)")
            .y_desc("share of Σ weighted variance (%)")
            .label_style((SANS, 17))
            .axis_desc_style((SANS, 18))
            .draw()
            .map_err(pe)?;
        let inside =
            TextStyle::from((SANS, 14).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        let above =
            TextStyle::from((SANS, 15).into_font()).pos(Pos::new(HPos::Center, VPos::Bottom));
        for (i, (_, strategies)) in by_n.iter().enumerate() {
            let mut sts = strategies.clone();
            sts.sort_by_key(|st| st.s);
            let total: f64 = sts
                .iter()
                .map(|st| st.weighted_variance_mean.max(0.0))
                .sum();
            let mut acc = 0.0;
            for st in &sts {
                let share = if total > 0.0 {
                    100.0 * st.weighted_variance_mean.max(0.0) / total
                } else {
                    0.0
                };
                let c = palette(st.s.max(0) as usize);
                let mut bar = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), acc),
                        (SegmentValue::Exact(i + 1), acc + share),
                    ],
                    c.filled(),
                );
                bar.set_margin(0, 0, 14, 14);
                chart.draw_series(std::iter::once(bar)).map_err(pe)?;
                if share >= 6.0 {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{} {:.0}%", st.name, share),
                            (SegmentValue::CenterOf(i), acc + share / 2.0),
                            inside.clone(),
                        )))
                        .map_err(pe)?;
                }
                acc += share;
            }
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("Σ = {}", fmt_num(total)),
                    (SegmentValue::CenterOf(i), 107.5),
                    above.clone(),
                )))
                .map_err(pe)?;
        }
        // Legend: colour = s, the number of light vertices.
        let text = TextStyle::from((SANS, 16).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        right
            .draw(&Text::new(
                "colour = s (light vertices)",
                (0, 60),
                text.clone(),
            ))
            .map_err(pe)?;
        for s_ in 0..=max_s {
            let y = 100 + 32 * s_ as i32;
            right
                .draw(&Rectangle::new(
                    [(0, y - 10), (22, y + 10)],
                    palette(s_).filled(),
                ))
                .map_err(pe)?;
            let what = match s_ {
                0 => "s = 0: eye walk hits light".to_string(),
                1 => "s = 1: light sample (NEE)".to_string(),
                k => format!("s = {k}"),
            };
            right
                .draw(&Text::new(what, (30, y), text.clone()))
                .map_err(pe)?;
        }
        right
            .draw(&Text::new(
                format!("weights: '{}'", pyr.estimator),
                (0, 120 + 32 * (max_s as i32 + 1)),
                text,
            ))
            .map_err(pe)?;
        Ok(())
    }
}

pub fn variance_by_length(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "variance-by-length", &VarianceByLength(&res.summary))
}
