//! Writing the results store from the finished accumulators: the
//! per-pixel images (mean, variance, MSE, relMSE, bias, largest sample)
//! and the summary figures (docs/notation.md#what-the-harness-measures).
//! The layout and the summary's types are `experiment::results`.

use std::path::Path;

use anyhow::{Context, Result};

use super::checkpoint::Accum;
use super::prepared::Prepared;
use super::reference::Reference;
use super::results::{
    slug, ConvergencePoint, EstimatorSummary, PyramidSummary, StrategySummary, Summary, Timing,
    SCHEMA_VERSION,
};
use crate::image::{write_bytes_atomically, Image};
use crate::stats::accum::{to_image, ErrorStats};
use crate::stats::median;

/// Writes an EXR, creating its folder.
pub(crate) fn write_exr(path: &Path, img: &Image) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    crate::image::write_exr(path, img)
}

pub(crate) fn mean_of(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

pub(crate) fn channel_means(v: &[f64]) -> [f64; 3] {
    let n = (v.len() / 3).max(1) as f64;
    let mut m = [0.0; 3];
    for c in v.chunks_exact(3) {
        for k in 0..3 {
            m[k] += c[k];
        }
    }
    m.map(|x| x / n)
}

/// The per-pixel error figures of one image's runs against a reference:
/// MSE, relMSE = MSE / (I*² + ε), bias m − I*, and the standard error of
/// the mean bias over pixels, taking pixels as independent:
/// sqrt(Σ (s²_p/R + var I*_p)) / P.
pub(crate) struct PixelFigures {
    pub mse: Vec<f64>,
    pub relmse: Vec<f64>,
    pub bias: Vec<f64>,
    pub bias_se: f64,
}

/// [`PixelFigures`] of the runs' `mean` and one-run `variance`, their
/// squared errors `err` against `ref_mean` (variance of that mean
/// `ref_var`), with ε = `eps`.
pub(crate) fn pixel_figures(
    mean: &[f64],
    variance: &[f64],
    err: &ErrorStats,
    ref_mean: &[f64],
    ref_var: &[f64],
    eps: f64,
) -> PixelFigures {
    let r = err.n as f64;
    let mse: Vec<f64> = err.sq_err.iter().map(|s| s / r).collect();
    let relmse: Vec<f64> = mse
        .iter()
        .zip(ref_mean)
        .map(|(m, i)| m / (i * i + eps))
        .collect();
    let bias: Vec<f64> = mean.iter().zip(ref_mean).map(|(m, i)| m - i).collect();
    let p = bias.len() as f64;
    let bias_se = (variance
        .iter()
        .zip(ref_var)
        .map(|(s, v)| s / r + v)
        .sum::<f64>())
    .sqrt()
        / p;
    PixelFigures {
        mse,
        relmse,
        bias,
        bias_se,
    }
}

/// Writes every image of the store into `dir` and returns the summary.
pub(crate) fn write_store(
    p: &Prepared,
    dir: &Path,
    accums: &[Accum],
    reference: &Reference,
) -> Result<Summary> {
    let (spec, scene, ests, levels) = (&p.spec, &p.scene, &p.estimators, &p.levels);
    let (owner, strategies, max_vertices) = (p.pyramid_owner, &p.strategies, p.max_vertices());
    let (w, h) = p.size();
    let img = |v: &[f64]| to_image(w, h, v);
    write_exr(&dir.join("reference/mean.exr"), &img(&reference.mean))?;
    write_exr(
        &dir.join("reference/variance.exr"),
        &img(&reference.variance),
    )?;
    let eps = spec.epsilon;
    let mut summaries = Vec::new();
    for (est, acc) in ests.iter().zip(accums) {
        let name = est.name();
        let r = acc.header.runs_done as f64;
        let base = dir.join("estimators").join(slug(&name));
        let variance = acc.stats.variance();
        let PixelFigures {
            mse,
            relmse,
            bias,
            bias_se,
        } = pixel_figures(
            &acc.stats.mean,
            &variance,
            &acc.err,
            &reference.mean,
            &reference.variance,
            eps,
        );
        write_exr(&base.join("mean.exr"), &img(&acc.stats.mean))?;
        write_exr(&base.join("variance.exr"), &img(&variance))?;
        write_exr(&base.join("mse.exr"), &img(&mse))?;
        write_exr(&base.join("relmse.exr"), &img(&relmse))?;
        write_exr(&base.join("bias.exr"), &img(&bias))?;
        write_exr(&base.join("max_sample.exr"), &img(&acc.err.max))?;
        let image_scale = mean_of(&acc.stats.mean).abs().max(1e-12);
        let max_sample_ratio = acc
            .err
            .max
            .iter()
            .zip(&acc.stats.mean)
            .map(|(mx, m)| mx / m.abs().max(1e-3 * image_scale))
            .fold(0.0, f64::max);
        let t = &acc.header.times;
        let rel_mse = mean_of(&relmse);
        let convergence = levels
            .iter()
            .enumerate()
            .map(|(l, &spp)| ConvergencePoint {
                spp,
                time_s: median(&acc.header.level_times[l]),
                mse: acc.header.level_mse[l] / r,
                rel_mse: acc.header.level_rel_mse[l] / r,
                runs_mse: acc
                    .header
                    .level_mse_runs
                    .get(l)
                    .cloned()
                    .unwrap_or_default(),
                runs_rel_mse: acc
                    .header
                    .level_rel_mse_runs
                    .get(l)
                    .cloned()
                    .unwrap_or_default(),
                runs_time_s: acc.header.level_times[l].clone(),
            })
            .collect();
        summaries.push(EstimatorSummary {
            name: name.clone(),
            slug: slug(&name),
            image_mean: channel_means(&acc.stats.mean),
            variance_mean: mean_of(&variance),
            mse: mean_of(&mse),
            rel_mse,
            bias: mean_of(&bias),
            bias_se,
            time: Timing {
                median_s: median(t),
                min_s: t.iter().cloned().fold(f64::INFINITY, f64::min),
                max_s: t.iter().cloned().fold(0.0, f64::max),
                per_run_s: t.clone(),
                shared_pass: false,
            },
            efficiency: 1.0 / (rel_mse * median(t)),
            efficiency_mse: 1.0 / (mean_of(&mse) * median(t)),
            relative_efficiency: 0.0,
            rays_per_run: acc.header.rays as f64 / r,
            nonfinite: acc.header.nonfinite,
            max_sample_ratio,
            notes: acc.header.notes.clone(),
            convergence,
            pilot: acc.header.pilot.summary(median(t)),
            lengths: super::optimum::length_variances(&acc.lengths),
        });
    }
    let best = summaries
        .iter()
        .map(|s| s.efficiency)
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max);
    for s in summaries.iter_mut() {
        s.relative_efficiency = if best > 0.0 { s.efficiency / best } else { 0.0 };
    }
    let pyramid = match owner {
        None => None,
        Some(k) => {
            let acc = &accums[k];
            let mut list = Vec::new();
            for (m, &st) in strategies.iter().enumerate() {
                let name = st.to_string();
                let base = dir.join("pyramid").join(&name);
                let (u, wt) = &acc.pyramid[m];
                let (uv, wv) = (u.variance(), wt.variance());
                write_exr(&base.join("unweighted/mean.exr"), &img(&u.mean))?;
                write_exr(&base.join("unweighted/variance.exr"), &img(&uv))?;
                write_exr(&base.join("weighted/mean.exr"), &img(&wt.mean))?;
                write_exr(&base.join("weighted/variance.exr"), &img(&wv))?;
                let weight: Vec<f64> = u
                    .mean
                    .iter()
                    .zip(&wt.mean)
                    .map(|(a, b)| if *a != 0.0 { b / a } else { 0.0 })
                    .collect();
                write_exr(&base.join("weight.exr"), &img(&weight))?;
                if let Some(o) = acc.oracle.get(m) {
                    write_exr(&base.join("unweighted/second_moment.exr"), &img(&o.mean))?;
                }
                list.push(StrategySummary {
                    name,
                    i: st.i(),
                    j: st.j(),
                    s: st.s() as i32,
                    t: st.t() as i32,
                    n: st.n() as i32,
                    unweighted_mean: channel_means(&u.mean),
                    weighted_mean: channel_means(&wt.mean),
                    unweighted_variance_mean: mean_of(&uv),
                    weighted_variance_mean: mean_of(&wv),
                });
            }
            if let Some(rb) = &acc.run_blocks {
                write_bytes_atomically(&dir.join("run_blocks.bin"), &rb.to_bytes())?;
            }
            Some(PyramidSummary {
                estimator: ests[k].name(),
                strategies: list,
                oracle: acc.oracle.len() == strategies.len(),
                pass_per_run_s: acc.header.pyramid_times.clone(),
                decomposition: super::decomposition::summarize(
                    &acc.pyramid.iter().map(|p| &p.1).collect::<Vec<_>>(),
                    &acc.lengths,
                    &acc.covariance,
                    &acc.header.covariance_runs,
                ),
            })
        }
    };
    let timings_note = match owner {
        Some(k) => format!(
            "timings are wall-clock seconds per run of one estimator alone; the strategy pyramid rides on '{}' in a second pass of the same seed, timed apart (pyramid.pass_per_run_s), so its time is that of the estimator alone",
            ests[k].name()
        ),
        None => "timings are wall-clock seconds per run of one estimator alone".into(),
    };
    let optimum = super::optimum::summarize(&summaries);
    Ok(Summary {
        schema_version: SCHEMA_VERSION,
        mislab_version: env!("CARGO_PKG_VERSION").into(),
        transport_version: crate::transport::TRANSPORT_VERSION.into(),
        experiment: spec.name.clone(),
        scene: scene.name.clone(),
        scene_id: p.scene_id.clone(),
        scene_facts: scene.facts(),
        width: w,
        height: h,
        max_vertices,
        spp: spec.spp,
        runs: accums.first().map_or(0, |a| a.header.runs_done),
        seed: spec.seed,
        epsilon: eps,
        pinhole: scene.camera.is_pinhole(),
        reference: reference.info.clone(),
        estimators: summaries,
        pyramid,
        timings_note,
        path_classes: super::classes::write_classes(p, dir, accums, reference)?,
        optimum,
    })
}
