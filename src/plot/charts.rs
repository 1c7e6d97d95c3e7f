//! Line and bar charts from `summary.json`: convergence, efficiency and
//! the per-path-length variance contributions of the strategies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{fmt_num, palette, pe, save, Figure, SANS};
use crate::experiment::results::{ConvergencePoint, Summary};
use crate::experiment::Results;

/// Size of the 2×2 convergence figure.
pub const CONVERGENCE_SIZE: (u32, u32) = (1400, 1110);

/// Height of the shared legend strip above the convergence panels.
const LEGEND_H: u32 = 60;

struct Convergence<'a>(&'a Summary);

/// Tick labels of one log axis in one format: plain numbers when every
/// value of the axis lies in [0.01, 10⁴), powers of ten (`10ᵏ`,
/// `a.b×10ᵏ`) otherwise.
pub(crate) fn axis_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let plain = lo >= 0.01 - 1e-12 && hi < 1e4;
    move |v: &f64| {
        let v = *v;
        if plain || v <= 0.0 || !v.is_finite() {
            return fmt_num(v);
        }
        let e = v.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m - 1.0).abs() < 1e-6 || (m - 10.0).abs() < 1e-5 {
            super::pow10_label(e + if m > 5.0 { 1 } else { 0 })
        } else {
            format!("{m:.1}×{}", super::pow10_label(e))
        }
    }
}

/// The range of positive finite values, widened by `pad` on a log scale
/// (a factor), or None.
fn log_bounds(values: impl IntoIterator<Item = f64>, pad: f64) -> Option<(f64, f64)> {
    let (lo, hi) = super::positive_extent(values)?;
    if hi <= lo * 1.0001 {
        return Some((lo / 2.0, hi * 2.0));
    }
    Some((lo / pad, hi * pad))
}

/// One panel's curve: (x, y, band of y over the runs, band of x).
type Curve = Vec<(f64, f64, Option<(f64, f64)>, Option<(f64, f64)>)>;

/// One log-log panel: y(point) against x(point) for every estimator,
/// with the spread over runs as a band (and, on a time axis, horizontal
/// whiskers), and a dashed line ∝ 1/x.
/// One coordinate of a convergence point: value and optional error bar.
type PointCoord = fn(&ConvergencePoint) -> (f64, Option<(f64, f64)>);

#[allow(clippy::too_many_arguments)]
fn loglog_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Summary,
    caption: &str,
    xdesc: &str,
    ydesc: &str,
    x: PointCoord,
    y: PointCoord,
) -> Result<()> {
    let curve = |e: &crate::experiment::results::EstimatorSummary| -> Curve {
        e.convergence
            .iter()
            .map(|p| {
                let ((a, ab), (b, bb)) = (x(p), y(p));
                (a, b, bb, ab)
            })
            .filter(|&(a, b, ..)| a.is_finite() && a > 0.0 && b.is_finite() && b > 0.0)
            .collect()
    };
    let curves: Vec<Curve> = s.estimators.iter().map(curve).collect();
    let xs = curves.iter().flatten().flat_map(|p| {
        let (lo, hi) = p.3.unwrap_or((p.0, p.0));
        [p.0, lo, hi]
    });
    // The guide ∝ 1/x, a factor 2 below the lowest last point of the
    // curves (so it never hides a curve that converges at the rate 1/N).
    let guide_at = curves
        .iter()
        .filter_map(|c| c.last().map(|p| (p.0, p.1)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let xr = log_bounds(xs, 1.08);
    let ys = curves.iter().flatten().flat_map(|p| {
        let (lo, hi) = p.2.unwrap_or((p.1, p.1));
        [p.1, lo, hi]
    });
    let guide_ys: Vec<f64> = match (xr, guide_at) {
        (Some((x0, x1)), Some((gx, gy))) => vec![gy / 2.0 * gx / x0, gy / 2.0 * gx / x1],
        _ => vec![],
    };
    let yr = log_bounds(ys.chain(guide_ys.iter().copied()), 1.25);
    let (Some(xr), Some(yr)) = (xr, yr) else {
        area.draw(&Text::new(
            format!("{caption}: no data"),
            (40, 40),
            (SANS, 20).into_font(),
        ))
        .map_err(pe)?;
        return Ok(());
    };
    let (fx, fy) = (axis_format(xr.0, xr.1), axis_format(yr.0, yr.1));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (SANS, 22))
        .margin(14)
        .x_label_area_size(56)
        .y_label_area_size(92)
        .build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc(xdesc)
        .y_desc(ydesc)
        .label_style((SANS, 16))
        .axis_desc_style((SANS, 18))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(pe)?;
    for (k, c) in curves.iter().enumerate() {
        let col = palette(k);
        let band: Vec<(f64, f64)> = c
            .iter()
            .filter_map(|p| p.2.map(|b| (p.0, b.0.max(yr.0), b.1)))
            .flat_map(|(x, lo, _)| [(x, lo)])
            .collect();
        let top: Vec<(f64, f64)> = c
            .iter()
            .filter_map(|p| p.2.map(|b| (p.0, b.1.min(yr.1))))
            .rev()
            .collect();
        if band.len() >= 2 {
            let poly: Vec<(f64, f64)> = band.into_iter().chain(top).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(poly, col.mix(0.16).filled())))
                .map_err(pe)?;
        }
        for p in c {
            if let Some((lo, hi)) = p.3 {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(lo.max(xr.0), p.1), (hi.min(xr.1), p.1)],
                        col.mix(0.7).stroke_width(1),
                    )))
                    .map_err(pe)?;
            }
        }
        let pts: Vec<(f64, f64)> = c.iter().map(|p| (p.0, p.1)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
            .map_err(pe)?;
        chart
            .draw_series(pts.into_iter().map(|q| Circle::new(q, 4, col.filled())))
            .map_err(pe)?;
    }
    if let Some((gx, gy)) = guide_at {
        let gy = gy / 2.0;
        let guide: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let x = xr.0 * (xr.1 / xr.0).powf(k as f64 / 40.0);
                (x, gy * gx / x)
            })
            .collect();
        chart
            .draw_series(DashedLineSeries::new(guide, 9, 7, GUIDE.stroke_width(2)))
            .map_err(pe)?;
    }
    Ok(())
}

const GUIDE: RGBColor = RGBColor(90, 90, 90);

/// The shared legend strip: one entry per estimator in the spec's order,
/// the guide and what the bands are.
fn legend_strip<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Summary) -> Result<()> {
    let style = TextStyle::from((SANS, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let y = (LEGEND_H / 2) as i32;
    let mut x = 30i32;
    let mut entry = |text: String, draw: &dyn Fn(i32) -> Result<()>| -> Result<()> {
        draw(x)?;
        area.draw(&Text::new(text.clone(), (x + 34, y), style.clone()))
            .map_err(pe)?;
        let (w, _) = area.estimate_text_size(&text, &style).map_err(pe)?;
        x += 34 + w as i32 + 26;
        Ok(())
    };
    for (k, e) in s.estimators.iter().enumerate() {
        let c = palette(k);
        entry(e.name.clone(), &|x| {
            area.draw(&Rectangle::new(
                [(x, y - 9), (x + 26, y + 9)],
                c.mix(0.16).filled(),
            ))
            .map_err(pe)?;
            area.draw(&PathElement::new(
                vec![(x, y), (x + 26, y)],
                c.stroke_width(3),
            ))
            .map_err(pe)
        })?;
    }
    entry("∝ 1/N (guide)".into(), &|x| {
        area.draw(&PathElement::new(
            vec![(x, y), (x + 10, y)],
            GUIDE.stroke_width(2),
        ))
        .map_err(pe)?;
        area.draw(&PathElement::new(
            vec![(x + 16, y), (x + 26, y)],
            GUIDE.stroke_width(2),
        ))
        .map_err(pe)
    })?;
    let runs = s
        .estimators
        .iter()
        .any(|e| e.convergence.iter().any(|p| !p.runs_rel_mse.is_empty()));
    if runs {
        entry(
            format!(
                "band / whiskers: {:.0}–{:.0} % of the {} runs",
                100.0 * super::spread::BAND.0,
                100.0 * super::spread::BAND.1,
                s.runs
            ),
            &|_| Ok(()),
        )?;
    }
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
        let (legend, panels) = root.split_vertically(LEGEND_H);
        legend_strip(&legend, s)?;
        let areas = panels.split_evenly((2, 2));
        let spp = "samples per pixel N";
        let time = "time T (s, median over runs)";
        let n = |p: &ConvergencePoint| (p.spp as f64, None);
        let t = |p: &ConvergencePoint| (p.time_s, super::spread::band(&p.runs_time_s));
        let rel = |p: &ConvergencePoint| (p.rel_mse, super::spread::band(&p.runs_rel_mse));
        let mse = |p: &ConvergencePoint| (p.mse, super::spread::band(&p.runs_mse));
        loglog_panel(&areas[0], s, "relMSE vs samples", spp, "relMSE", n, rel)?;
        loglog_panel(&areas[1], s, "relMSE vs time", time, "relMSE", t, rel)?;
        loglog_panel(
            &areas[2],
            s,
            "MSE vs samples",
            spp,
            "MSE (radiance²)",
            n,
            mse,
        )?;
        loglog_panel(&areas[3], s, "MSE vs time", time, "MSE (radiance²)", t, mse)?;
        Ok(())
    }
}

pub fn convergence(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "convergence", &Convergence(&res.summary))
}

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
        // Legend entries only for the s that draw a bar (a share > 0).
        let shown_s: std::collections::BTreeSet<i32> = pyr
            .strategies
            .iter()
            .filter(|st| st.weighted_variance_mean > 0.0)
            .map(|st| st.s.max(0))
            .collect();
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
        for (row, &s_) in shown_s.iter().enumerate() {
            let s_ = s_ as usize;
            let y = 100 + 32 * row as i32;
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
                (0, 120 + 32 * shown_s.len() as i32),
                text,
            ))
            .map_err(pe)?;
        Ok(())
    }
}

pub fn variance_by_length(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    save(plots, "variance-by-length", &VarianceByLength(&res.summary))
}
