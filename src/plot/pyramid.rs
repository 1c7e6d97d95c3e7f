//! The strategy pyramid in the layout of Veach's thesis, fig. 10.3: one
//! row per path length n (vertices), one column per strategy C[i,j]
//! ordered by s = i + 1 light vertices, rows centred so the sheet is a
//! pyramid, for unweighted and weighted contributions, the effective
//! weights and the per-pixel relative variance. A strategy that cannot
//! produce a path (C[i,−1] with a pinhole camera: nothing hits the lens)
//! is the same "impossible" marker in all four sheets.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;

use super::colour::{self, false_colour, thumbnail, Field, Scale};
use super::save;
use super::sheet::{bar_for, log_scale_of, Cell, Grid, Swatch};
use crate::experiment::Results;

/// Thumbnail width the sheets aim at.
const PYRAMID_THUMB: u32 = 176;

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
    // Row labels with the per-row exposure (image sheets) and without
    // (false-colour sheets, where an exposure means nothing).
    let mut rows = Vec::new();
    let mut rows_plain = Vec::new();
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
        rows_plain.push(vec![format!("n = {n}"), format!("length {}", n - 1)]);
        // Centred rows (a pyramid); within a row by s = i + 1.
        let mut strategies = strategies.clone();
        strategies.sort_by_key(|st| st.s);
        let offset = (max_count - strategies.len()) as f64 / 2.0;
        for (rank, st) in strategies.iter().enumerate() {
            let labels = vec![st.name.clone(), format!("(s,t) = ({},{})", st.s, st.t)];
            let x = offset + rank as f64;
            // No eye vertex and a pinhole: no light subpath can hit the lens.
            let impossible = s.pinhole && st.j == -1;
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
                    impossible,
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
            relvars.push((x, r, labels.clone(), rv, impossible));
        }
    }
    let rv_scale = log_scale_of(relvars.iter().flat_map(|(.., f, _)| f.data.iter().copied()));
    for (x, row, labels, f, impossible) in &relvars {
        let (w, h, rgb) = false_colour(f, rv_scale, PYRAMID_THUMB);
        sheets[3].push(Cell {
            x: *x,
            row: *row,
            labels: labels.clone(),
            w,
            h,
            rgb,
            impossible: *impossible,
        });
    }
    let any_impossible = relvars.iter().any(|r| r.4);
    let base = format!(
        "{} · {}×{} · rows: path length (n vertices), columns: strategy C[i,j] = (s,t) = (i+1, j+1) light/eye vertices",
        s.scene, s.width, s.height
    );
    let tm_note = format!(
        "Exposure: reference mean → {} at {:+.1} EV, plus the per-row EV shown (the row total exposed like the reference); sRGB.",
        colour::KEY,
        stops
    );
    let impossible = Swatch::Impossible(
        "impossible: the strategy cannot produce a path (C[i,−1]: no eye vertex, pinhole camera)"
            .into(),
    );
    let mut image_legend = vec![];
    let mut colour_legend = vec![Swatch::no_data("no contribution in this pixel")];
    if any_impossible {
        image_legend.push(impossible.clone());
        colour_legend.push(impossible);
    }
    let mut relvar_legend = colour_legend.clone();
    relvar_legend.insert(1, Swatch::Colour(colour::OVER, "above the scale".into()));
    let specs = [
        (
            "pyramid-unweighted",
            "strategy pyramid: unweighted contributions",
            None,
            tm_note.clone(),
            &rows,
            image_legend.clone(),
        ),
        (
            "pyramid-weighted",
            "strategy pyramid: weighted contributions",
            None,
            format!("Weights of '{}'. {tm_note}", pyr.estimator),
            &rows,
            image_legend,
        ),
        (
            "pyramid-weights",
            "strategy pyramid: effective MIS weights",
            Some(bar_for(Scale::Linear { lo: 0.0, hi: 1.0 }, "weight")),
            format!(
                "Weight = mean weighted / mean unweighted ('{}').",
                pyr.estimator
            ),
            &rows_plain,
            colour_legend,
        ),
        (
            "pyramid-relvar",
            "strategy pyramid: per-pixel relative variance",
            Some(bar_for(rv_scale, "s²/m² (log)")),
            format!(
                "Variance of one run ({} spp) of the strategy alone over its squared mean.",
                s.spp
            ),
            &rows_plain,
            relvar_legend,
        ),
    ];
    let mut files = Vec::new();
    for ((stem, title, bar, note, row_labels, legend), cells) in specs.into_iter().zip(sheets) {
        let grid = Grid {
            title: format!("{}: {title}", s.experiment),
            subtitle: base.clone(),
            row_labels: row_labels.clone(),
            cells,
            bar,
            legend,
            note,
        };
        files.extend(save(plots, stem, &grid)?);
    }
    Ok(files)
}
