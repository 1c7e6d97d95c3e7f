//! The per-path-length variance chart from `summary.json`: the share of
//! each strategy in the weighted variance of every path length, stacked
//! bars coloured by s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{fmt_num, palette, pe, save, Figure, SANS};
use crate::experiment::results::Summary;
use crate::experiment::Results;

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
