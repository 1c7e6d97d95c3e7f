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
/// pyramid order) and the per-length sums' stats.
pub(crate) fn summarize(
    weighted: &[&PixelStats],
    lengths: &[PixelStats],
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
            LengthDecomposition {
                n: n as u32,
                variance,
                parts,
                covariance: variance - parts,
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
