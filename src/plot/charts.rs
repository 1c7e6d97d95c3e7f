//! The convergence chart from `summary.json` (log-log relMSE and MSE
//! versus spp and time, a shared legend), and the log-axis helpers the
//! other line charts (`efficiency`) share.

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
pub(super) fn log_bounds(values: impl IntoIterator<Item = f64>, pad: f64) -> Option<(f64, f64)> {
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

pub(super) const GUIDE: RGBColor = RGBColor(90, 90, 90);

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
