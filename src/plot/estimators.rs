//! The estimator sheets: the reference and every estimator's mean, the
//! per-pixel relMSE maps and the bias maps z_p = (m_p − I*_p) / s.e.,
//! hatched where `check`'s CLT guard left the block out of test 1.

use std::path::{Path, PathBuf};

use anyhow::Result;
use statrs::distribution::{ContinuousCDF, StudentsT};

use super::check::CheckData;
use super::colour::{self, false_colour, hatch, thumbnail, Field, Scale};
use super::sheet::{bar_for, columns, log_scale_of, Cell, Grid, Swatch};
use super::{fmt_num, save};
use crate::experiment::Results;

/// Thumbnail width the sheets aim at.
const ESTIMATOR_THUMB: u32 = 256;

/// P(|T| > 3) for Student's t with `dof` degrees of freedom (the normal
/// tail when dof is not positive).
pub fn t_tail_3(dof: f64) -> f64 {
    match StudentsT::new(0.0, 1.0, dof) {
        Ok(t) if dof > 0.0 => 2.0 * (1.0 - t.cdf(3.0)),
        _ => 2.0 * (1.0 - statrs::distribution::Normal::standard().cdf(3.0)),
    }
}

/// The reference PNG and the estimator sheets (means, relMSE, bias/s.e.).
/// Also returns the relMSE maps' colour scale (the viewer uses it).
pub fn images(
    res: &Results,
    check: Option<&CheckData>,
    plots: &Path,
) -> Result<(Vec<PathBuf>, Scale)> {
    let s = &res.summary;
    let stops = colour::tonemap_stops(s.reference.mean);
    let reference = res.image("reference/mean.exr")?;
    let refv = res.image("reference/variance.exr")?;
    let mut files = Vec::new();
    let path = plots.join("reference.png");
    crate::image::write_png_preview(&path, &reference, stops)?;
    files.push(path);

    let n_est = s.estimators.len();
    let place_in = |per_row: usize| move |k: usize| ((k % per_row) as f64, k / per_row);
    let place = place_in(columns(n_est + 1));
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
        impossible: false,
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
            labels: vec![
                e.name.clone(),
                format!("relMSE of one run ({} spp)", s.spp),
                fmt_num(e.rel_mse),
            ],
            w: tw,
            h: th,
            rgb,
            impossible: false,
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
        legend: vec![],
        note: "Tone mapping: exposure to the reference mean, clamp, sRGB; magenta = non-finite."
            .into(),
    };
    files.extend(save(plots, "estimators-mean", &grid)?);

    // relMSE maps, one shared log scale.
    let scale = log_scale_of(relmse.iter().flat_map(|f| f.data.iter().copied()));
    let relmse_scale = scale;
    let place = place_in(columns(n_est));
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
                impossible: false,
            }
        })
        .collect();
    let grid = Grid {
        title: format!("{}: per-pixel relMSE", s.experiment),
        subtitle: short.clone(),
        row_labels: vec![],
        cells,
        bar: Some(bar_for(scale, "relMSE (log)")),
        legend: vec![
            Swatch::no_data("no value"),
            Swatch::Colour(colour::OVER, "above the scale".into()),
        ],
        note: format!(
            "relMSE_p of one run = (1/R) Σ_r (I_p,r − I*_p)² / (I*_p² + ε), ε = {}, mean over channels; one scale.",
            s.epsilon
        ),
    };
    files.extend(save(plots, "errors-relmse", &grid)?);

    // Bias / s.e. maps; under H0 z_p is ≈ Student's t with R − 1 dof.
    let scale = Scale::Signed { m: 4.0 };
    let expected = t_tail_3(s.runs as f64 - 1.0);
    let (w, h) = (s.width, s.height);
    let cells = s
        .estimators
        .iter()
        .zip(&zmaps)
        .enumerate()
        .map(|(k, (e, f))| {
            let (tw, th, mut rgb) = false_colour(f, scale, ESTIMATOR_THUMB);
            let guarded: Vec<bool> = match check {
                Some(c) => {
                    let g = c.guarded(&e.name);
                    (0..w * h).map(|p| g(p % w, p / w)).collect()
                }
                None => vec![false; (w * h) as usize],
            };
            hatch(&mut rgb, (tw, th), (w, h), |p| guarded[p]);
            let (x, row) = place(k);
            let n = f.data.iter().filter(|v| v.is_finite()).count();
            let big = f.data.iter().filter(|v| v.abs() > 3.0).count();
            let big_kept = f
                .data
                .iter()
                .zip(&guarded)
                .filter(|(v, g)| v.abs() > 3.0 && !**g)
                .count();
            let kept = f
                .data
                .iter()
                .zip(&guarded)
                .filter(|(v, g)| v.is_finite() && !**g)
                .count();
            let mut labels = vec![e.name.clone(), format!("|z| > 3: {big} of {n} px")];
            if check.is_some() {
                labels.push(format!("|z| > 3 outside hatching: {big_kept} of {kept} px"));
            }
            Cell {
                x,
                row,
                labels,
                w: tw,
                h: th,
                rgb,
                impossible: false,
            }
        })
        .collect();
    let mut legend = vec![Swatch::no_data("no value")];
    let hatch_note = match check {
        Some(c) => {
            legend.push(Swatch::Hatched(format!(
                "CLT guard of check left this {k}×{k} block out: t is not meaningful here (skewed, heavy-tailed runs)",
                k = c.block
            )));
            ""
        }
        None => {
            " Run `mislab check` to hatch the blocks where the CLT guard says t is meaningless."
        }
    };
    let grid = Grid {
        title: format!("{}: signed bias / standard error per pixel", s.experiment),
        subtitle: format!(
            "z_p = mean_c(m_p − I*_p) / mean_c(√(s²_p/R + Var I*_p)), R = {} runs, clamped to ±4 · {short}",
            s.runs
        ),
        row_labels: vec![],
        cells,
        bar: Some(bar_for(scale, "z = bias / s.e.")),
        legend,
        note: format!(
            "Blue: below the reference, red: above. If unbiased, z_p ≈ Student's t with R − 1 = {} dof: |z| > 3 expected in {:.2} % of pixels.{hatch_note}",
            s.runs.saturating_sub(1),
            100.0 * expected
        ),
    };
    files.extend(save(plots, "errors-zbias", &grid)?);
    Ok((files, relmse_scale))
}
