//! Image sheets: grids of labelled thumbnails with an optional colour bar
//! (with an overflow box for clipped log scales) and a legend of
//! swatches (no data, hatched, impossible). The sheets themselves are
//! drawn by `estimators` (means, relMSE and bias maps) and `pyramid`.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colour::{quantile, Scale, HATCH, NO_DATA, OVER};
use super::{decade_range, fmt_num, pe, Figure, SANS};

const MARGIN: i32 = 20;
const TITLE_H: i32 = 78;
const GAP: i32 = 18;
const LINE_H: i32 = 21;
const BAR_W: i32 = 190;
const NOTE_H: i32 = 34;
const LEGEND_H: i32 = 34;

/// Grey of the "impossible" marker: a strategy that cannot produce a path.
pub const IMPOSSIBLE: [u8; 3] = [205, 205, 205];

/// One thumbnail with the text lines drawn above it.
pub struct Cell {
    /// Column position (fractional for centred rows).
    pub x: f64,
    pub row: usize,
    pub labels: Vec<String>,
    pub w: u32,
    pub h: u32,
    pub rgb: Vec<u8>,
    /// Drawn as the "impossible" marker (grey, crossed) instead of `rgb`.
    pub impossible: bool,
}

/// A legend entry: a swatch and its text.
#[derive(Clone, Debug)]
pub enum Swatch {
    /// A plain colour.
    Colour([u8; 3], String),
    /// The hatching of `colour::hatch` over white.
    Hatched(String),
    /// The "impossible" marker.
    Impossible(String),
}

impl Swatch {
    pub fn no_data(text: &str) -> Swatch {
        Swatch::Colour(NO_DATA, text.into())
    }
}

/// Columns for `n` panels of one kind: at most six, rows as full as
/// possible (5 → one row of 5, 7 → 4 + 3, 8 → 4 + 4).
pub fn columns(n: usize) -> usize {
    let n = n.max(1);
    n.div_ceil(n.div_ceil(6))
}

/// A vertical colour bar: the scale, a caption, tick values.
pub struct ColourBar {
    pub scale: Scale,
    pub caption: String,
    pub ticks: Vec<f64>,
}

/// A sheet of thumbnails.
pub struct Grid {
    pub title: String,
    pub subtitle: String,
    /// Up to two lines per row.
    pub row_labels: Vec<Vec<String>>,
    pub cells: Vec<Cell>,
    pub bar: Option<ColourBar>,
    pub legend: Vec<Swatch>,
    pub note: String,
}

impl Grid {
    fn cols(&self) -> f64 {
        self.cells.iter().map(|c| c.x + 1.0).fold(1.0, f64::max)
    }
    fn rows(&self) -> usize {
        self.cells.iter().map(|c| c.row + 1).max().unwrap_or(1)
    }
    fn thumb(&self) -> (i32, i32) {
        let w = self.cells.iter().map(|c| c.w).max().unwrap_or(64) as i32;
        let h = self.cells.iter().map(|c| c.h).max().unwrap_or(64) as i32;
        (w, h)
    }
    fn label_lines(&self) -> i32 {
        self.cells.iter().map(|c| c.labels.len()).max().unwrap_or(0) as i32
    }
    fn row_label_w(&self) -> i32 {
        if self.row_labels.is_empty() {
            0
        } else {
            150
        }
    }
    /// (cell width, cell height).
    fn cell(&self) -> (i32, i32) {
        let (tw, th) = self.thumb();
        (
            (tw + GAP).max(150),
            th + GAP + LINE_H * self.label_lines() + 4,
        )
    }
}

impl Figure for Grid {
    fn size(&self) -> (u32, u32) {
        let (cw, ch) = self.cell();
        let bar = if self.bar.is_some() { BAR_W } else { 0 };
        let w = 2 * MARGIN + self.row_label_w() + (self.cols() * cw as f64).ceil() as i32 + bar;
        let grid_h = self.rows() as i32 * ch;
        let legend = if self.legend.is_empty() { 0 } else { LEGEND_H };
        let h = TITLE_H
            + grid_h.max(if self.bar.is_some() { 320 } else { 0 })
            + legend
            + NOTE_H
            + MARGIN;
        (w.max(760) as u32, h as u32)
    }
    fn svg(&self) -> bool {
        false
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (w, h) = self.size();
        let (w, h) = (w as i32, h as i32);
        let title = TextStyle::from((SANS, 26).into_font()).color(&BLACK);
        let sub = TextStyle::from((SANS, 17).into_font()).color(&RGBColor(60, 60, 60));
        let label = TextStyle::from((SANS, 17).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(self.title.clone(), (MARGIN, 14), title))
            .map_err(pe)?;
        root.draw(&Text::new(self.subtitle.clone(), (MARGIN, 48), sub.clone()))
            .map_err(pe)?;
        let (cw, ch) = self.cell();
        let (_, th) = self.thumb();
        let x0 = MARGIN + self.row_label_w();
        for (r, lines) in self.row_labels.iter().enumerate() {
            let y = TITLE_H + r as i32 * ch + LINE_H * self.label_lines() + th / 2 - LINE_H;
            for (k, l) in lines.iter().enumerate() {
                let style = if k == 0 {
                    TextStyle::from((SANS, 19).into_font()).color(&BLACK)
                } else {
                    sub.clone()
                };
                root.draw(&Text::new(l.clone(), (MARGIN, y + k as i32 * 24), style))
                    .map_err(pe)?;
            }
        }
        for c in &self.cells {
            let cx = x0 + (c.x * cw as f64) as i32 + cw / 2;
            let top = TITLE_H + c.row as i32 * ch;
            for (k, l) in c.labels.iter().enumerate() {
                root.draw(&Text::new(
                    l.clone(),
                    (cx, top + k as i32 * LINE_H),
                    label.clone(),
                ))
                .map_err(pe)?;
            }
            let ix = cx - c.w as i32 / 2;
            let iy = top + LINE_H * self.label_lines() + 4 + (th - c.h as i32) / 2;
            if c.impossible {
                impossible_marker(root, (ix, iy), (c.w as i32, c.h as i32))?;
            } else if let Some(el) =
                BitMapElement::with_owned_buffer((ix, iy), (c.w, c.h), c.rgb.clone())
            {
                root.draw(&el).map_err(pe)?;
            }
            root.draw(&Rectangle::new(
                [(ix - 1, iy - 1), (ix + c.w as i32, iy + c.h as i32)],
                BLACK.stroke_width(1),
            ))
            .map_err(pe)?;
        }
        if let Some(bar) = &self.bar {
            let bx = w - MARGIN - BAR_W + 24;
            let top = TITLE_H + 30;
            let bottom = (h - NOTE_H - MARGIN - 10).min(top + 420);
            draw_bar(root, bar, bx, top, bottom)?;
        }
        if !self.legend.is_empty() {
            draw_legend(root, &self.legend, (MARGIN, h - NOTE_H - LEGEND_H + 4))?;
        }
        root.draw(&Text::new(self.note.clone(), (MARGIN, h - NOTE_H), sub))
            .map_err(pe)?;
        Ok(())
    }
}

/// The "impossible" marker: a light grey box with a cross.
fn impossible_marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    (w, h): (i32, i32),
) -> Result<()> {
    let [r, g, b] = IMPOSSIBLE;
    root.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        RGBColor(r, g, b).filled(),
    ))
    .map_err(pe)?;
    let ink = RGBColor(120, 120, 120).stroke_width(2);
    root.draw(&PathElement::new(vec![(x, y), (x + w, y + h)], ink))
        .map_err(pe)?;
    root.draw(&PathElement::new(vec![(x + w, y), (x, y + h)], ink))
        .map_err(pe)?;
    Ok(())
}

/// A row of legend swatches (22 px) with their texts, from `(x, y)`.
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    legend: &[Swatch],
    (mut x, y): (i32, i32),
) -> Result<()> {
    let style = TextStyle::from((SANS, 16).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for s in legend {
        let (x0, y0, x1, y1) = (x, y, x + 22, y + 22);
        let text = match s {
            Swatch::Colour([r, g, b], t) => {
                root.draw(&Rectangle::new(
                    [(x0, y0), (x1, y1)],
                    RGBColor(*r, *g, *b).filled(),
                ))
                .map_err(pe)?;
                t
            }
            Swatch::Hatched(t) => {
                let [r, g, b] = HATCH;
                for k in (-22..22).step_by(8) {
                    let a = (x0 + k.max(0), y0 + (-k).max(0));
                    let len = 22 - k.abs();
                    root.draw(&PathElement::new(
                        vec![a, (a.0 + len, a.1 + len)],
                        RGBColor(r, g, b).stroke_width(3),
                    ))
                    .map_err(pe)?;
                }
                t
            }
            Swatch::Impossible(t) => {
                impossible_marker(root, (x0, y0), (22, 22))?;
                t
            }
        };
        root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
            .map_err(pe)?;
        root.draw(&Text::new(text.clone(), (x1 + 8, y + 11), style.clone()))
            .map_err(pe)?;
        let (tw, _) = root.estimate_text_size(text, &style).map_err(pe)?;
        x = x1 + 8 + tw as i32 + 28;
    }
    Ok(())
}

/// Draws a vertical colour bar of width 26 from `top` to `bottom` (high
/// values at the top) with labelled ticks to its right.
fn draw_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bar: &ColourBar,
    x: i32,
    top: i32,
    bottom: i32,
) -> Result<()> {
    let style = TextStyle::from((SANS, 16).into_font()).color(&BLACK);
    root.draw(&Text::new(
        bar.caption.clone(),
        (x - 14, top - 26),
        style.clone(),
    ))
    .map_err(pe)?;
    if let Scale::Log { hi, .. } = bar.scale {
        // Overflow box above the bar: the colour of values above the
        // clipped top of the scale.
        let [r, g, b] = OVER;
        let (y0, y1) = (top, top + 20);
        root.draw(&Rectangle::new(
            [(x, y0), (x + 26, y1)],
            RGBColor(r, g, b).filled(),
        ))
        .map_err(pe)?;
        root.draw(&Rectangle::new(
            [(x, y0), (x + 26, y1)],
            BLACK.stroke_width(1),
        ))
        .map_err(pe)?;
        root.draw(&Text::new(
            format!("> {}", fmt_num(hi)),
            (x + 36, (y0 + y1) / 2),
            style.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(pe)?;
    }
    let top = if matches!(bar.scale, Scale::Log { .. }) {
        top + 30
    } else {
        top
    };
    let span = (bottom - top).max(1);
    for y in top..bottom {
        let t = 1.0 - (y - top) as f64 / span as f64;
        let [r, g, b] = bar.scale.colour_at(t);
        root.draw(&Rectangle::new(
            [(x, y), (x + 26, y + 1)],
            RGBColor(r, g, b).filled(),
        ))
        .map_err(pe)?;
    }
    root.draw(&Rectangle::new(
        [(x, top), (x + 26, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(pe)?;
    let tick = style.pos(Pos::new(HPos::Left, VPos::Center));
    for &v in &bar.ticks {
        let t = bar.scale.t(v);
        if !t.is_finite() {
            continue;
        }
        let y = bottom - (t.clamp(0.0, 1.0) * span as f64).round() as i32;
        root.draw(&PathElement::new(vec![(x + 26, y), (x + 32, y)], BLACK))
            .map_err(pe)?;
        root.draw(&Text::new(fmt_num(v), (x + 36, y), tick.clone()))
            .map_err(pe)?;
    }
    Ok(())
}

/// Decade ticks of a log scale (every other decade beyond eight).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().round() as i32, hi.log10().round() as i32);
    let step = if b - a > 8 { 2 } else { 1 };
    (a..=b).step_by(step).map(|k| 10f64.powi(k)).collect()
}

/// A log colour scale around the 1 %..99.5 % quantiles of the positive
/// values, widened to whole decades (at least one).
pub fn log_scale_of(values: impl IntoIterator<Item = f64> + Clone) -> Scale {
    let pos = || {
        values
            .clone()
            .into_iter()
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    let lo = quantile(pos(), 0.01);
    let hi = quantile(pos(), 0.995);
    match lo.zip(hi).and_then(|(a, b)| decade_range([a, b])) {
        Some((lo, hi)) => Scale::Log { lo, hi },
        None => Scale::Log { lo: 1e-3, hi: 1.0 },
    }
}

pub fn bar_for(scale: Scale, caption: &str) -> ColourBar {
    let ticks = match scale {
        Scale::Log { lo, hi } => log_ticks(lo, hi),
        Scale::Linear { lo, hi } => (0..=4).map(|k| lo + (hi - lo) * k as f64 / 4.0).collect(),
        Scale::Signed { m } => (-2..=2).map(|k| m * k as f64 / 2.0).collect(),
    };
    ColourBar {
        scale,
        caption: caption.into(),
        ticks,
    }
}
