//! The distance to the optimum (issue 19, docs/estimators.md "Distance to
//! the optimum"): for every estimator of an experiment that lists
//! `optimal`, its one-run variance divided by that of `optimal`, for the
//! whole image and per path length n, and its relMSE and efficiency over
//! optimal's. Everything from the experiment's independent runs: the
//! per-length variances are those of each estimator's own per-length
//! images (`RenderSettings::lengths`, accumulated over its runs like its
//! image), nothing predicted.

use serde::{Deserialize, Serialize};

use super::results::EstimatorSummary;
use crate::stats::accum::PixelStats;

/// The estimator every ratio is taken against.
pub const OPTIMUM: &str = "optimal";

/// The one-run variance of an estimator's length-n image, mean over
/// pixels and channels.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LengthVariance {
    pub n: u32,
    #[serde(deserialize_with = "super::results::nullable::f64")]
    pub variance: f64,
}

/// Per length, from the runs' per-length stats (index n − 2).
pub(crate) fn length_variances(lengths: &[PixelStats]) -> Vec<LengthVariance> {
    lengths
        .iter()
        .enumerate()
        .filter(|(_, s)| s.n >= 2)
        .map(|(l, s)| {
            let v = s.variance();
            LengthVariance {
                n: l as u32 + 2,
                variance: v.iter().sum::<f64>() / v.len().max(1) as f64,
            }
        })
        .collect()
}

/// One estimator's figures over those of `optimal` (None where optimal's
/// is 0 or not finite).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct OptimumRow {
    pub name: String,
    /// Whole image: one-run variance, relMSE, efficiency (pilot in T).
    pub variance: Option<f64>,
    pub rel_mse: Option<f64>,
    pub efficiency: Option<f64>,
    /// Per path length n: the variance of its length-n image over
    /// optimal's.
    pub per_length: Vec<LengthRatio>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LengthRatio {
    pub n: u32,
    pub variance: Option<f64>,
}

/// The rows of every estimator, None without `optimal`.
pub(crate) fn summarize(ests: &[EstimatorSummary]) -> Option<Vec<OptimumRow>> {
    let opt = ests.iter().find(|e| e.name == OPTIMUM)?;
    let ratio = |a: f64, b: f64| (b > 0.0 && b.is_finite() && a.is_finite()).then(|| a / b);
    Some(
        ests.iter()
            .map(|e| OptimumRow {
                name: e.name.clone(),
                variance: ratio(e.variance_mean, opt.variance_mean),
                rel_mse: ratio(e.rel_mse, opt.rel_mse),
                efficiency: ratio(e.efficiency, opt.efficiency),
                per_length: e
                    .lengths
                    .iter()
                    .filter_map(|l| {
                        let o = opt.lengths.iter().find(|o| o.n == l.n)?;
                        Some(LengthRatio {
                            n: l.n,
                            variance: ratio(l.variance, o.variance),
                        })
                    })
                    .collect(),
            })
            .collect(),
    )
}
