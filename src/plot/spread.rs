//! Spread over the R runs for the charts: quantile bands of the
//! convergence curves and a bootstrap interval of the efficiency
//! 1/(relMSE·T), relMSE = mean of the runs' relMSE_r, T = median of the
//! runs' times T_r (as in `summary.json`).

use crate::rng::mix64;

/// Coverage of the efficiency interval.
pub const COVERAGE: f64 = 0.95;
/// Bootstrap resamples.
pub const RESAMPLES: usize = 2000;
/// Quantiles of the convergence bands (10 % and 90 % of the runs).
pub const BAND: (f64, f64) = (0.1, 0.9);

/// The `q`-quantile (0..1) of `v`, linear between order statistics
/// (None if `v` is empty or not finite).
pub fn quantile(v: &[f64], q: f64) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let x = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let k = x.floor() as usize;
    let f = x - k as f64;
    Some(if k + 1 < s.len() {
        s[k] * (1.0 - f) + s[k + 1] * f
    } else {
        s[k]
    })
}

/// (lo, hi) quantiles [`BAND`] of `v`.
pub fn band(v: &[f64]) -> Option<(f64, f64)> {
    Some((quantile(v, BAND.0)?, quantile(v, BAND.1)?))
}

/// Bootstrap draws of the efficiency 1/(mean(relMSE_r) · median(T_r)):
/// the R runs resampled with replacement (pairs (relMSE_r, T_r) of one run
/// stay together), [`RESAMPLES`] times from a fixed `seed`. Empty when the
/// runs are missing or their lengths differ.
pub fn efficiency_draws(rel_mse: &[f64], times: &[f64], seed: u64) -> Vec<f64> {
    let r = rel_mse.len();
    if r < 2 || times.len() != r {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(RESAMPLES);
    let mut t = vec![0.0; r];
    let mut counter = seed;
    for _ in 0..RESAMPLES {
        let mut sum = 0.0;
        for slot in t.iter_mut() {
            counter = counter.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let k = (mix64(counter) % r as u64) as usize;
            sum += rel_mse[k];
            *slot = times[k];
        }
        let med = quantile(&t, 0.5).unwrap_or(f64::NAN);
        out.push(1.0 / (sum / r as f64 * med));
    }
    out
}

/// The percentile interval of `draws_a / best`, the efficiency of one
/// estimator relative to the best one's point estimate `best`.
pub fn relative_interval(draws: &[f64], best: f64) -> Option<(f64, f64)> {
    if draws.is_empty() || !(best > 0.0) {
        return None;
    }
    let rel: Vec<f64> = draws.iter().map(|d| d / best).collect();
    let a = (1.0 - COVERAGE) / 2.0;
    Some((quantile(&rel, a)?, quantile(&rel, 1.0 - a)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_bootstrap() {
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
        assert_eq!(quantile(&[1.0, 2.0], 0.5), Some(1.5));
        assert_eq!(quantile(&[], 0.5), None);
        // Identical runs: no spread.
        let d = efficiency_draws(&[0.5; 8], &[2.0; 8], 1);
        assert_eq!(d.len(), RESAMPLES);
        assert!(d.iter().all(|&x| (x - 1.0).abs() < 1e-12));
        // Spread runs: an interval around the point estimate 1/(0.5·2).
        let rel: Vec<f64> = (0..16).map(|k| 0.3 + 0.4 * (k as f64 / 15.0)).collect();
        let d = efficiency_draws(&rel, &[2.0; 16], 1);
        let (lo, hi) = relative_interval(&d, 1.0).unwrap();
        assert!(lo < 1.0 && hi > 1.0 && hi - lo < 0.5, "{lo} {hi}");
        // Same seed, same draws.
        assert_eq!(d, efficiency_draws(&rel, &[2.0; 16], 1));
    }
}
