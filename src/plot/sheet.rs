//! Image sheets: grids of labelled thumbnails with an optional colour bar.
//!
//! - [`pyramid`]: the strategy pyramid in the layout of Veach's thesis,
//!   fig. 10.3 — one row per path length n (vertices), one column per
//!   strategy C[i,j] ordered by s = i + 1 light vertices, rows centred so
//!   the sheet is a pyramid — for unweighted and weighted contributions,
//!   the effective weights and the per-pixel relative variance.
//! - [`images`]: the reference, every estimator's mean, and per estimator
//!   the relMSE map and the bias map (m_p − I*_p) / s.e.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colour::{self, false_colour, quantile, thumbnail, Field, Scale};
use super::{decade_range, fmt_num, pe, save, Figure, SANS};
use crate::experiment::Results;

const MARGIN: i32 = 20;
const TITLE_H: i32 = 78;
const GAP: i32 = 18;
const LINE_H: i32 = 21;
const BAR_W: i32 = 190;
const NOTE_H: i32 = 34;

/// One thumbnail with the text lines drawn above it.
pub struct Cell {
    /// Column position (fractional for centred rows).
    pub x: f64,
    pub row: usize,
    pub labels: Vec<String>,
    pub w: u32,
    pub h: u32,
    pub rgb: Vec<u8>,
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
        let h = TITLE_H + grid_h.max(if self.bar.is_some() { 320 } else { 0 }) + NOTE_H + MARGIN;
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
            if let Some(el) = BitMapElement::with_owned_buffer((ix, iy), (c.w, c.h), c.rgb.clone())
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
        root.draw(&Text::new(self.note.clone(), (MARGIN, h - NOTE_H), sub))
            .map_err(pe)?;
        Ok(())
    }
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
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().round() as i32, hi.log10().round() as i32);
    let step = if b - a > 8 { 2 } else { 1 };
    (a..=b).step_by(step).map(|k| 10f64.powi(k)).collect()
}

/// A log colour scale around the 1 %..99.5 % quantiles of the positive
/// values, widened to whole decades (at least one).
fn log_scale_of(values: impl IntoIterator<Item = f64> + Clone) -> Scale {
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

fn bar_for(scale: Scale, caption: &str) -> ColourBar {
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

/// Thumbnail width the sheets aim at.
const PYRAMID_THUMB: u32 = 176;
const ESTIMATOR_THUMB: u32 = 256;

/// The reference PNG and the estimator sheets (means, relMSE, bias/s.e.).
pub fn images(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let s = &res.summary;
    let stops = colour::tonemap_stops(s.reference.mean);
    let reference = res.image("reference/mean.exr")?;
    let refv = res.image("reference/variance.exr")?;
    let mut files = Vec::new();
    let path = plots.join("reference.png");
    crate::image::write_png_preview(&path, &reference, stops)?;
    files.push(path);

    let per_row = 4usize;
    let place = |k: usize| ((k % per_row) as f64, k / per_row);
    let res_line = format!(
        "{} · {}×{} · {} spp × {} runs · exposure {:+.1} EV (reference mean → {})",
        s.scene,
        s.width,
        s.height,
        s.spp,
        s.runs,
        stops,
        colour::KEY
    );
    let short = format!(
        "{} · {}×{} · {} spp × {} runs",
        s.scene, s.width, s.height, s.spp, s.runs
    );
    // Means.
    let (tw, th, rgb) = thumbnail(&reference, stops, ESTIMATOR_THUMB);
    let mut cells = vec![Cell {
        x: 0.0,
        row: 0,
        labels: vec!["reference".into(), format!("{} spp", s.reference.spp)],
        w: tw,
        h: th,
        rgb,
    }];
    let mut relmse = Vec::new();
    let mut zmaps = Vec::new();
    for (k, e) in s.estimators.iter().enumerate() {
        let mean = res.estimator_image(&e.name, "mean")?;
        let (tw, th, rgb) = thumbnail(&mean, stops, ESTIMATOR_THUMB);
        let (x, row) = place(k + 1);
        cells.push(Cell {
            x,
            row,
            labels: vec![e.name.clone(), format!("relMSE {}", fmt_num(e.rel_mse))],
            w: tw,
            h: th,
            rgb,
        });
        relmse.push(Field::channel_mean(
            &res.estimator_image(&e.name, "relmse")?,
        ));
        // z_p = mean_c(bias_c) / mean_c(se_c), se_c = sqrt(s²_c / R + var*_c):
        // exact for perfectly correlated channels, conservative otherwise.
        let bias = Field::channel_mean(&res.estimator_image(&e.name, "bias")?);
        let var = res.estimator_image(&e.name, "variance")?;
        let r = s.runs.max(1) as f64;
        let se = Field {
            width: var.width,
            height: var.height,
            data: var
                .data
                .iter()
                .zip(&refv.data)
                .map(|(v, rv)| {
                    (0..3)
                        .map(|c| (v[c].max(0.0) as f64 / r + rv[c].max(0.0) as f64).sqrt())
                        .sum::<f64>()
                        / 3.0
                })
                .collect(),
        };
        zmaps.push(bias.zip(&se, |b, d| if d > 0.0 { b / d } else { f64::NAN }));
    }
    let grid = Grid {
        title: format!("{}: reference and estimator means", s.experiment),
        subtitle: res_line.clone(),
        row_labels: vec![],
        cells,
        bar: None,
        note: "Tone mapping: exposure to the reference mean, clamp, sRGB; magenta = non-finite."
            .into(),
    };
    files.extend(save(plots, "estimators-mean", &grid)?);

    // relMSE maps, one shared log scale.
    let scale = log_scale_of(relmse.iter().flat_map(|f| f.data.iter().copied()));
    let cells = s
        .estimators
        .iter()
        .zip(&relmse)
        .enumerate()
        .map(|(k, (e, f))| {
            let (tw, th, rgb) = false_colour(f, scale, ESTIMATOR_THUMB);
            let (x, row) = place(k);
            Cell {
                x,
                row,
                labels: vec![e.name.clone(), format!("mean {}", fmt_num(e.rel_mse))],
                w: tw,
                h: th,
                rgb,
            }
        })
        .collect();
    let grid = Grid {
        title: format!("{}: per-pixel relMSE", s.experiment),
        subtitle: short.clone(),
        row_labels: vec![],
        cells,
        bar: Some(bar_for(scale, "relMSE (log)")),
        note: format!(
            "relMSE_p = (1/R) Σ_r (I_p,r − I*_p)² / (I*_p² + ε), ε = {}, mean over channels; one scale; grey = no value.",
            s.epsilon
        ),
    };
    files.extend(save(plots, "errors-relmse", &grid)?);

    // Bias / s.e. maps.
    let scale = Scale::Signed { m: 4.0 };
    let cells = s
        .estimators
        .iter()
        .zip(&zmaps)
        .enumerate()
        .map(|(k, (e, f))| {
            let (tw, th, rgb) = false_colour(f, scale, ESTIMATOR_THUMB);
            let (x, row) = place(k);
            let n = f.data.iter().filter(|v| v.is_finite()).count();
            let big = f.data.iter().filter(|v| v.abs() > 3.0).count();
            Cell {
                x,
                row,
                labels: vec![e.name.clone(), format!("|z| > 3: {big} of {n} px")],
                w: tw,
                h: th,
                rgb,
            }
        })
        .collect();
    let grid = Grid {
        title: format!("{}: signed bias / standard error per pixel", s.experiment),
        subtitle: format!(
            "z_p = mean_c(m_p − I*_p) / mean_c(√(s²_p/R + Var I*_p)), R = {} runs, clamped to ±4 · {short}",
            s.runs
        ),
        row_labels: vec![],
        cells,
        bar: Some(bar_for(scale, "z = bias / s.e.")),
        note: "Blue: below the reference, red: above; if unbiased, |z| > 3 in ≈ 0.3 % of pixels; grey = no value.".into(),
    };
    files.extend(save(plots, "errors-zbias", &grid)?);
    Ok(files)
}

/// The four pyramid sheets (fig. 10.3 of Veach's thesis, by layout).
pub fn pyramid(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let s = &res.summary;
    let Some(pyr) = &s.pyramid else {
        return Ok(vec![]);
    };
    let stops = colour::tonemap_stops(s.reference.mean);
    let y_ref = colour::luminance(s.reference.mean);
    let by_n: BTreeMap<i32, Vec<_>> = pyr.strategies.iter().fold(BTreeMap::new(), |mut m, st| {
        m.entry(st.n).or_insert_with(Vec::new).push(st);
        m
    });
    let max_count = by_n.values().map(Vec::len).max().unwrap_or(1);
    let mut rows = Vec::new();
    let mut sheets: [Vec<Cell>; 4] = Default::default();
    let mut relvars = Vec::new();
    for (r, (&n, strategies)) in by_n.iter().enumerate() {
        // Per row: exposure to the reference mean as if the row's total
        // (sum of the weighted means) were the whole image, whole stops.
        let y_row: f64 = strategies
            .iter()
            .map(|st| colour::luminance(st.weighted_mean))
            .sum();
        let boost = if y_row > 0.0 && y_ref > 0.0 {
            (y_ref / y_row).log2().round().clamp(0.0, 10.0) + 0.0
        } else {
            0.0
        };
        rows.push(vec![
            format!("n = {n}"),
            format!("length {} · {:+.0} EV", n - 1, boost),
        ]);
        // Centred rows (a pyramid); within a row by s = i + 1.
        let mut strategies = strategies.clone();
        strategies.sort_by_key(|st| st.s);
        let offset = (max_count - strategies.len()) as f64 / 2.0;
        for (rank, st) in strategies.iter().enumerate() {
            let labels = vec![st.name.clone(), format!("(s,t) = ({},{})", st.s, st.t)];
            let x = offset + rank as f64;
            let um = res.pyramid_image(&st.name, "unweighted", "mean")?;
            let uv = res.pyramid_image(&st.name, "unweighted", "variance")?;
            let wm = res.pyramid_image(&st.name, "weighted", "mean")?;
            let wt = res.pyramid_image(&st.name, "weight", "")?;
            let st_stops = stops + boost as f32;
            let mut cell = |k: usize, (w, h, rgb): (u32, u32, Vec<u8>)| {
                sheets[k].push(Cell {
                    x,
                    row: r,
                    labels: labels.clone(),
                    w,
                    h,
                    rgb,
                })
            };
            cell(0, thumbnail(&um, st_stops, PYRAMID_THUMB));
            cell(1, thumbnail(&wm, st_stops, PYRAMID_THUMB));
            let m = Field::channel_mean(&um);
            let weight =
                Field::channel_mean(&wt).zip(&m, |w, m| if m > 0.0 { w } else { f64::NAN });
            cell(
                2,
                false_colour(&weight, Scale::Linear { lo: 0.0, hi: 1.0 }, PYRAMID_THUMB),
            );
            // Relative variance of one run of the strategy alone: s²_p / m_p².
            let rv = Field::channel_mean(&uv)
                .zip(&m, |v, m| if m > 0.0 { v / (m * m) } else { f64::NAN });
            relvars.push((x, r, labels.clone(), rv));
        }
    }
    let rv_scale = log_scale_of(relvars.iter().flat_map(|(.., f)| f.data.iter().copied()));
    for (x, row, labels, f) in &relvars {
        let (w, h, rgb) = false_colour(f, rv_scale, PYRAMID_THUMB);
        sheets[3].push(Cell {
            x: *x,
            row: *row,
            labels: labels.clone(),
            w,
            h,
            rgb,
        });
    }
    let base = format!(
        "{} · {}×{} · rows: path length (n vertices), columns: strategy C[i,j] = (s,t) = (i+1, j+1) light/eye vertices",
        s.scene, s.width, s.height
    );
    let tm_note = format!(
        "Exposure: reference mean → {} at {:+.1} EV, plus the per-row EV shown (the row total exposed like the reference); sRGB.",
        colour::KEY,
        stops
    );
    let specs = [
        (
            "pyramid-unweighted",
            "strategy pyramid: unweighted contributions",
            None,
            tm_note.clone(),
        ),
        (
            "pyramid-weighted",
            "strategy pyramid: weighted contributions",
            None,
            format!("Weights of '{}'. {tm_note}", pyr.estimator),
        ),
        (
            "pyramid-weights",
            "strategy pyramid: effective MIS weights",
            Some(bar_for(Scale::Linear { lo: 0.0, hi: 1.0 }, "weight")),
            format!(
                "Weight = mean weighted / mean unweighted ('{}'); grey: the strategy has no contribution.",
                pyr.estimator
            ),
        ),
        (
            "pyramid-relvar",
            "strategy pyramid: per-pixel relative variance",
            Some(bar_for(rv_scale, "s²/m² (log)")),
            format!(
                "Variance of one run ({} spp) of the strategy alone over its squared mean; grey: no contribution.",
                s.spp
            ),
        ),
    ];
    let mut files = Vec::new();
    for ((stem, title, bar, note), cells) in specs.into_iter().zip(sheets) {
        let grid = Grid {
            title: format!("{}: {title}", s.experiment),
            subtitle: base.clone(),
            row_labels: rows.clone(),
            cells,
            bar,
            note,
        };
        files.extend(save(plots, stem, &grid)?);
    }
    Ok(files)
}
