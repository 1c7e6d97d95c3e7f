//! The path classes of a store in the report (README "Path classes"): one
//! image strip per class (the reference's class image and every
//! estimator's, one row, tone mapped like the whole image so that the
//! classes compare), the table of estimator × class relative efficiency
//! with the best per class marked, and one sentence per class naming the
//! winner and by how much.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::colour::{self, thumbnail};
use super::fmt_num;
use super::save;
use super::sheet::{Cell, Grid};
use crate::experiment::classes::ClassSummary;
use crate::experiment::results::{slug, Summary};
use crate::experiment::Results;

/// Thumbnail width of a strip.
const THUMB: u32 = 160;

/// The stem of class k's strip: `classes-c<k>`.
pub fn strip_stem(k: usize) -> String {
    format!("classes-c{k}")
}

/// One strip per class: `plots/classes-c<k>.png`.
pub fn strips(res: &Results, plots: &Path) -> Result<Vec<PathBuf>> {
    let s = &res.summary;
    let stops = colour::tonemap_stops(s.reference.mean);
    let mut files = Vec::new();
    for (k, c) in s.path_classes.iter().enumerate() {
        let mut cells = Vec::new();
        let reference = res.image(&format!("{}/reference/mean.exr", c.dir))?;
        let (w, h, rgb) = thumbnail(&reference, stops, THUMB);
        cells.push(Cell {
            x: 0.0,
            row: 0,
            labels: vec![
                "reference".into(),
                format!("mean {}", fmt_num(lum(c.reference_mean))),
            ],
            w,
            h,
            rgb,
            impossible: false,
        });
        for (e, est) in c.estimators.iter().enumerate() {
            let img = res.image(&format!(
                "{}/estimators/{}/mean.exr",
                c.dir,
                slug(&est.name)
            ))?;
            let (w, h, rgb) = thumbnail(&img, stops, THUMB);
            cells.push(Cell {
                x: (e + 1) as f64,
                row: 0,
                labels: vec![est.name.clone(), format!("relMSE {}", fmt_num(est.rel_mse))],
                w,
                h,
                rgb,
                impossible: false,
            });
        }
        let grid = Grid {
            title: format!("{}: path class {}", s.experiment, c.expression),
            subtitle: format!(
                "class mean / image mean: {:.3} · {} spp × {} runs",
                lum(c.reference_mean) / lum(s.reference.mean).max(1e-30),
                s.spp,
                s.runs
            ),
            row_labels: vec![],
            cells,
            bar: None,
            legend: vec![],
            note: "Tone mapped as the whole image, so classes compare; relMSE against the reference's class.".into(),
        };
        files.extend(save(plots, &strip_stem(k), &grid)?);
    }
    Ok(files)
}

fn lum(c: [f64; 3]) -> f64 {
    colour::luminance(c)
}

/// The table: a header (estimator, then one column per class) and one row
/// per estimator of relative efficiencies, the best of a class marked ★.
pub fn table(s: &Summary) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header = vec!["estimator".to_string()];
    header.extend(s.path_classes.iter().map(|c| c.expression.clone()));
    let rows = s
        .estimators
        .iter()
        .enumerate()
        .map(|(e, est)| {
            let mut row = vec![est.name.clone()];
            for c in &s.path_classes {
                let r = c
                    .estimators
                    .get(e)
                    .map_or(f64::NAN, |x| x.relative_efficiency);
                let mark = if best(c).is_some_and(|b| b == e) {
                    " ★"
                } else {
                    ""
                };
                row.push(format!("{}×{mark}", fmt_num(r)));
            }
            row
        })
        .collect();
    (header, rows)
}

/// The index of the most efficient estimator of a class, if any is finite.
fn best(c: &ClassSummary) -> Option<usize> {
    (0..c.estimators.len())
        .filter(|&e| c.estimators[e].efficiency.is_finite())
        .max_by(|&a, &b| {
            c.estimators[a]
                .efficiency
                .total_cmp(&c.estimators[b].efficiency)
        })
}

/// One sentence per class: the winner and its margin over the runner-up.
pub fn sentences(s: &Summary) -> Vec<String> {
    s.path_classes
        .iter()
        .map(|c| {
            let Some(b) = best(c) else {
                return format!("{}: no estimator has a finite efficiency (the class is empty or exact).", c.expression);
            };
            let win = &c.estimators[b];
            let second = (0..c.estimators.len())
                .filter(|&e| e != b && c.estimators[e].efficiency.is_finite())
                .max_by(|&x, &y| c.estimators[x].efficiency.total_cmp(&c.estimators[y].efficiency));
            let share = lum(c.reference_mean) / lum(s.reference.mean).max(1e-30);
            match second {
                Some(k) => format!(
                    "{} ({:.1} % of the image): {} is the most efficient, {}× the next best ({}) and {}× the least efficient.",
                    c.expression,
                    100.0 * share,
                    win.name,
                    fmt_num(win.efficiency / c.estimators[k].efficiency),
                    c.estimators[k].name,
                    fmt_num(win.efficiency / c.estimators.iter().map(|x| x.efficiency).filter(|x| x.is_finite()).fold(f64::INFINITY, f64::min)),
                ),
                None => format!("{} ({:.1} % of the image): only {} has a finite efficiency.", c.expression, 100.0 * share, win.name),
            }
        })
        .collect()
}
