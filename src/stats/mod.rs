//! Statistics: goodness-of-fit tests for samplers (`chi2`), per-pixel
//! accumulators (`accum`), the multiple-comparison correction (`sidak`)
//! and the median. The hypothesis tests of estimators are `check::welch`.

pub mod accum;
pub mod chi2;
pub mod sidak;

/// Median of `v` (the mean of the middle two for an even count, 0 for an
/// empty list); NaNs sort last. The runs' times of a results store, the
/// ratios of `bench --rounds`.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    match s.len() {
        0 => 0.0,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_even_and_empty_lists() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&[3.0, 1.0, 2.0, 10.0]), 2.5);
        assert_eq!(super::median(&[]), 0.0);
    }
}
