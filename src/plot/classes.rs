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
use crate::experiment::classes::{best_unbiased, is_biased, ClassSummary};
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
/// per estimator of relative efficiencies (to the best estimator of the
/// class that is not biased there), the best marked ★, a biased one
/// (|bias| > 5 s.e.: it misses paths of the class) marked "biased".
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
                let Some(x) = c.estimators.get(e) else {
                    row.push("–".into());
                    continue;
                };
                let r = x.efficiency / best_unbiased(&c.estimators);
                let mark = if best(c) == Some(e) {
                    " ★"
                } else if is_biased(x.bias, x.bias_se) {
                    " (biased)"
                } else {
                    ""
                };
                if r.is_finite() {
                    row.push(format!("{}×{mark}", fmt_num(r)));
                } else {
                    row.push(format!("n/a{mark}"));
                }
            }
            row
        })
        .collect();
    (header, rows)
}

/// Is estimator `e` a candidate for the best of class `c`: not biased
/// there, with a finite efficiency?
fn eligible(c: &ClassSummary, e: usize) -> bool {
    let x = &c.estimators[e];
    x.efficiency.is_finite() && !is_biased(x.bias, x.bias_se)
}

/// The eligible estimators of class `c`, most efficient first.
fn ranking(c: &ClassSummary) -> Vec<usize> {
    let mut r: Vec<usize> = (0..c.estimators.len())
        .filter(|&e| eligible(c, e))
        .collect();
    r.sort_by(|&a, &b| {
        c.estimators[b]
            .efficiency
            .total_cmp(&c.estimators[a].efficiency)
    });
    r
}

/// The index of the most efficient estimator of a class that is not
/// biased there, if any has a finite efficiency.
fn best(c: &ClassSummary) -> Option<usize> {
    ranking(c).first().copied()
}

/// " Biased here (…): a, b." naming the estimators that miss paths of `c`.
fn biased_note(c: &ClassSummary) -> String {
    let names: Vec<String> = c
        .estimators
        .iter()
        .filter(|x| is_biased(x.bias, x.bias_se))
        .map(|x| format!("{} (z = {:.0})", x.name, x.bias / x.bias_se))
        .collect();
    if names.is_empty() {
        String::new()
    } else {
        format!(
            " Biased here, not ranked (they miss paths of the class): {}.",
            names.join(", ")
        )
    }
}

/// One sentence per class: the winner among the unbiased estimators, its
/// margin over the runner-up and over the last, and the biased ones.
pub fn sentences(s: &Summary) -> Vec<String> {
    s.path_classes
        .iter()
        .map(|c| {
            let r = ranking(c);
            let share = lum(c.reference_mean) / lum(s.reference.mean).max(1e-30);
            let eff = |k: usize| c.estimators[k].efficiency;
            let text = match r.as_slice() {
                [] => format!(
                    "{}: no unbiased estimator has a finite efficiency (the class is empty or exact here).",
                    c.expression
                ),
                [only] => format!(
                    "{} ({:.1} % of the image): only {} is unbiased with a finite efficiency.",
                    c.expression,
                    100.0 * share,
                    c.estimators[*only].name
                ),
                [b, k, rest @ ..] => format!(
                    "{} ({:.1} % of the image): {} is the most efficient, {}× the next best ({}) and {}× the least efficient ({}).",
                    c.expression,
                    100.0 * share,
                    c.estimators[*b].name,
                    fmt_num(eff(*b) / eff(*k)),
                    c.estimators[*k].name,
                    fmt_num(eff(*b) / eff(*rest.last().unwrap_or(k))),
                    c.estimators[*rest.last().unwrap_or(k)].name,
                ),
            };
            text + &biased_note(c)
        })
        .collect()
}
