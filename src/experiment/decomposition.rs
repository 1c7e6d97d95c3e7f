//! The variance decomposition of an estimator that covers every strategy
//! (the pyramid's owner), per path length n (docs/estimators.md):
//!   Var(Σ_s Y_s) = Σ_s Var(Y_s) + Σ_{s≠s'} Cov(Y_s, Y_s'),
//! Y_s the weighted image w_s F_s of strategy s of length n in one run.
//! Σ_s Var(Y_s) comes from the pyramid's weighted images; Var(Σ_s Y_s)
//! from the per-length sums of the same runs (accumulated per pixel, so
//! the covariance is estimated per pixel, then averaged): the covariance
//! is their difference. Strategies of one length share the same two
//! subpaths, so this is the cost (or gain) of reusing every prefix of
//! both walks. Measured over the R independent runs of the pyramid pass.
//!
//! Beside it, the in-pass estimate of the same covariance
//! (`RenderSettings::covariance`, `transport::render::covariance`): per
//! pixel, from the spp passes of each run, averaged over the runs, with
//! its standard error over the runs (the runs' image means). Both
//! estimate Σ_{s≠s'} Cov(Y_s, Y_s') of one run's length-n image; the
//! in-pass one needs no second run, the from-runs one no assumption on the
//! passes.

use serde::{Deserialize, Serialize};

use crate::image::Image;
use crate::stats::accum::PixelStats;

/// The decomposition of one length, means over pixels and channels of
/// the one-run variances.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LengthDecomposition {
    pub n: u32,
    /// Var(Σ_s Y_s): the variance of the estimator's length-n image.
    pub variance: f64,
    /// Σ_s Var(Y_s).
    pub parts: f64,
    /// variance − parts: the covariance terms between strategies.
    pub covariance: f64,
    /// The in-pass estimate of the covariance terms (mean over the runs)
    /// and its standard error over the runs; None in stores without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance_in_pass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance_in_pass_se: Option<f64>,
}

/// Number of lengths 2..=max whose strategies (n + 1 each) make up a
/// pyramid of `strategies` entries.
pub(crate) fn lengths_of(strategies: usize) -> usize {
    let (mut n, mut total) = (2, 0);
    while total < strategies {
        total += n + 1;
        n += 1;
    }
    n - 2
}

/// The weighted images of the pyramid (`RenderOutput::pyramid`, order n =
/// 2.., s = 0..=n) summed per length.
pub(crate) fn length_sums(pyramid: &[(String, Image, Image)]) -> Vec<Image> {
    let mut out = Vec::new();
    let mut k = 0;
    let mut n = 2;
    while k < pyramid.len() {
        let w = &pyramid[k].2;
        let mut sum = Image::new(w.width, w.height);
        for (_, _, wt) in &pyramid[k..(k + n + 1).min(pyramid.len())] {
            for (a, b) in sum.data.iter_mut().zip(&wt.data) {
                for c in 0..3 {
                    a[c] += b[c];
                }
            }
        }
        out.push(sum);
        k += n + 1;
        n += 1;
    }
    out
}

/// The decomposition from the pyramid's weighted stats (`weighted[m]`,
/// pyramid order), the per-length sums' stats, and the in-pass
/// covariance's stats and per-run image means (empty without them).
pub(crate) fn summarize(
    weighted: &[&PixelStats],
    lengths: &[PixelStats],
    in_pass: &[PixelStats],
    in_pass_runs: &[Vec<f64>],
) -> Vec<LengthDecomposition> {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let mut k = 0;
    lengths
        .iter()
        .enumerate()
        .map(|(l, sum)| {
            let n = l + 2;
            let parts: f64 = weighted[k..k + n + 1]
                .iter()
                .map(|w| mean(&w.variance()))
                .sum();
            k += n + 1;
            let variance = mean(&sum.variance());
            let (covariance_in_pass, covariance_in_pass_se) = match in_pass_runs.get(l) {
                Some(runs) if !runs.is_empty() => {
                    let m = mean(runs);
                    let r = runs.len() as f64;
                    let var =
                        runs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (r - 1.0).max(1.0);
                    debug_assert!(in_pass.get(l).is_none_or(|s| s.n == runs.len() as u64));
                    (Some(m), Some((var / r).sqrt()))
                }
                _ => (None, None),
            };
            LengthDecomposition {
                n: n as u32,
                variance,
                parts,
                covariance: variance - parts,
                covariance_in_pass,
                covariance_in_pass_se,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_match_the_pyramid() {
        assert_eq!(lengths_of(0), 0);
        assert_eq!(lengths_of(3), 1);
        assert_eq!(lengths_of(3 + 4 + 5), 3);
    }
}
