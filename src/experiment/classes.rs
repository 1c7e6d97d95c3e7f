//! The path classes of a results store (README "Path classes"): per class
//! k, `classes/c<k>/reference/{mean,variance}.exr` and
//! `classes/c<k>/estimators/<slug>/{mean,variance}.exr`, and in
//! summary.json per class and estimator the class image's mean, its
//! relMSE against the reference's class image, bias ± s.e. and the
//! efficiency 1/(relMSE_k · T), T the median time of the estimator's
//! WHOLE run (a class is not rendered apart, so no class has a time of its
//! own; the time includes the classification).

use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::checkpoint::Accum;
use super::prepared::Prepared;
use super::reference::{class_dir, Reference};
use super::results::{nullable, slug};
use super::store::{channel_means, mean_of, pixel_figures, write_exr};
use crate::stats::accum::to_image;
use crate::stats::median;

/// |bias| / s.e. above which an estimator's class image counts as biased:
/// it misses paths of the class (nee and lt-nee where a connection would
/// touch a delta vertex), and a small relMSE then only says the class is
/// dim (relMSE's ε dominates), not that the estimator is good there.
pub const BIASED_Z: f64 = 5.0;

/// Is a class estimate with mean bias `bias` ± `se` biased ([`BIASED_Z`])?
pub fn is_biased(bias: f64, se: f64) -> bool {
    bias.abs() > BIASED_Z * se
}

/// The best efficiency of a class among the estimators that are not
/// biased there (0 when there is none).
pub fn best_unbiased(ests: &[ClassEstimator]) -> f64 {
    ests.iter()
        .filter(|s| !is_biased(s.bias, s.bias_se))
        .map(|s| s.efficiency)
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max)
}

/// One estimator's figures in one class.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassEstimator {
    pub name: String,
    #[serde(deserialize_with = "nullable::rgb")]
    pub image_mean: [f64; 3],
    /// Mean over pixels and channels of the class image's per-pixel MSE
    /// against the reference's class image.
    #[serde(deserialize_with = "nullable::f64")]
    pub mse: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub rel_mse: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub bias: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub bias_se: f64,
    /// The median time of the whole run (the same for every class).
    #[serde(deserialize_with = "nullable::f64")]
    pub time_s: f64,
    /// 1 / (rel_mse · time_s).
    #[serde(deserialize_with = "nullable::f64")]
    pub efficiency: f64,
    /// efficiency / the best efficiency in this class among the
    /// estimators that are not biased there ([`is_biased`]).
    #[serde(deserialize_with = "nullable::f64")]
    pub relative_efficiency: f64,
}

/// One path class of the store.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassSummary {
    /// The expression, or "other" for the last class.
    pub expression: String,
    /// Its folder in the store, `classes/c<k>`.
    pub dir: String,
    #[serde(deserialize_with = "nullable::rgb")]
    pub reference_mean: [f64; 3],
    pub estimators: Vec<ClassEstimator>,
}

/// Writes the class images of the store into `dir` and returns their
/// summaries (empty without path classes).
pub(crate) fn write_classes(
    p: &Prepared,
    dir: &Path,
    accums: &[Accum],
    reference: &Reference,
) -> Result<Vec<ClassSummary>> {
    let Some(classes) = &p.classes else {
        return Ok(Vec::new());
    };
    let (w, h) = p.size();
    let img = |v: &[f64]| to_image(w, h, v);
    let mut out = Vec::new();
    for (k, (ref_mean, ref_var)) in reference.classes.iter().enumerate() {
        let cdir = class_dir(k);
        let base = dir.join(&cdir);
        write_exr(&base.join("reference/mean.exr"), &img(ref_mean))?;
        write_exr(&base.join("reference/variance.exr"), &img(ref_var))?;
        let mut ests = Vec::new();
        for (est, acc) in p.estimators.iter().zip(accums) {
            let (stats, err) = &acc.classes[k];
            let name = est.name();
            let variance = stats.variance();
            let e = base.join("estimators").join(slug(&name));
            write_exr(&e.join("mean.exr"), &img(&stats.mean))?;
            write_exr(&e.join("variance.exr"), &img(&variance))?;
            let f = pixel_figures(
                &stats.mean,
                &variance,
                err,
                ref_mean,
                ref_var,
                p.spec.epsilon,
            );
            let t = median(&acc.header.times);
            ests.push(ClassEstimator {
                name,
                image_mean: channel_means(&stats.mean),
                mse: mean_of(&f.mse),
                rel_mse: mean_of(&f.relmse),
                bias: mean_of(&f.bias),
                bias_se: f.bias_se,
                time_s: t,
                efficiency: 1.0 / (mean_of(&f.relmse) * t),
                relative_efficiency: 0.0,
            });
        }
        let best = best_unbiased(&ests);
        for s in ests.iter_mut() {
            s.relative_efficiency = if best > 0.0 {
                s.efficiency / best
            } else {
                f64::NAN
            };
        }
        out.push(ClassSummary {
            expression: classes.name(k).to_string(),
            dir: cdir,
            reference_mean: channel_means(ref_mean),
            estimators: ests,
        });
    }
    Ok(out)
}
