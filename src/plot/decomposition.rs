//! `covariance-by-length.{png,svg}`: the variance decomposition of the
//! pyramid's estimator per path length (`experiment::decomposition`) as
//! stacked bars, each length scaled to its Σ_s Var(Y_s) = 100 %: the
//! strategies' own variances (blue) and the covariance between the
//! strategies of that length on top (orange when it adds variance, a red
//! bar cut from the top when it removes some), and a black tick at the
//! covariance estimated within the passes of each run (when the store has
//! it), labelled with it and its standard error.

use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{pe, save, Figure, SANS};
use crate::experiment::results::Summary;
use crate::experiment::Results;

struct CovarianceByLength<'a>(&'a Summary);

impl Figure for CovarianceByLength<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 640)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let s = self.0;
        let Some(pyr) = &s.pyramid else { return Ok(()) };
        let rows: Vec<_> = (pyr.decomposition.iter())
            .filter(|d| d.parts > 0.0)
            .collect();
        let share = |d: &crate::experiment::decomposition::LengthDecomposition| {
            100.0 * d.covariance / d.parts
        };
        let in_pass = |d: &crate::experiment::decomposition::LengthDecomposition| {
            d.covariance_in_pass.map(|c| 100.0 * c / d.parts)
        };
        let top = rows
            .iter()
            .map(|d| 100.0 + share(d).max(in_pass(d).unwrap_or(0.0)).max(0.0))
            .fold(100.0, f64::max)
            * 1.16;
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: variance of '{}' per path length, own variances and covariances",
                    s.experiment, pyr.estimator
                ),
                (SANS, 22),
            )
            .margin(16)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d((0..rows.len().max(1) - 1).into_segmented(), 0f64..top)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(rows.len().max(1))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => rows
                    .get(*i)
                    .map(|d| format!("n = {}", d.n))
                    .unwrap_or_default(),
                _ => String::new(),
            })
            .y_desc("% of Σ_s Var(w_s F_s) (blue = 100 %); label: covariance")
            .x_desc("path length (vertices n); orange: + covariance, red: − covariance")
            .label_style((SANS, 17))
            .axis_desc_style((SANS, 18))
            .draw()
            .map_err(pe)?;
        let above =
            TextStyle::from((SANS, 15).into_font()).pos(Pos::new(HPos::Center, VPos::Bottom));
        let orange = RGBColor(230, 140, 30);
        for (i, d) in rows.iter().enumerate() {
            let c = share(d);
            let bar = |lo: f64, hi: f64, colour: RGBColor| {
                let mut r = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), lo),
                        (SegmentValue::Exact(i + 1), hi),
                    ],
                    colour.filled(),
                );
                r.set_margin(0, 0, 20, 20);
                r
            };
            chart
                .draw_series([bar(0.0, 100.0, RGBColor(70, 110, 190))])
                .map_err(pe)?;
            let (lo, hi, colour) = if c >= 0.0 {
                (100.0, 100.0 + c, orange)
            } else {
                ((100.0 + c).max(0.0), 100.0, RED)
            };
            chart.draw_series([bar(lo, hi, colour)]).map_err(pe)?;
            chart
                .draw_series([Text::new(
                    format!("{c:+.0} %"),
                    (SegmentValue::CenterOf(i), 100.0 + c.max(0.0) + 1.0),
                    above.clone(),
                )])
                .map_err(pe)?;
            if let Some(p) = in_pass(d) {
                let se = d.covariance_in_pass_se.map_or(0.0, |e| 100.0 * e / d.parts);
                let y = (100.0 + p).max(0.0);
                chart
                    .draw_series([PathElement::new(
                        vec![(SegmentValue::Exact(i), y), (SegmentValue::Exact(i + 1), y)],
                        BLACK.stroke_width(3),
                    )])
                    .map_err(pe)?;
                let top_of = 100.0 + c.max(0.0).max(p.max(0.0));
                chart
                    .draw_series([Text::new(
                        format!("in pass {p:+.0} ± {se:.0} %"),
                        (SegmentValue::CenterOf(i), top_of + 5.0),
                        above.clone(),
                    )])
                    .map_err(pe)?;
            }
        }
        Ok(())
    }
}

pub fn covariance_by_length(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let has = (res.summary.pyramid.as_ref()).is_some_and(|p| !p.decomposition.is_empty());
    if !has {
        return Ok(Vec::new());
    }
    save(
        plots,
        "covariance-by-length",
        &CovarianceByLength(&res.summary),
    )
}
