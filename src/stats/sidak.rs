//! Šidák's correction for m tests at family-wise level α: the per-test
//! level 1 − (1 − α)^(1/m) and its inverse, the adjusted p-value
//! 1 − (1 − p)^m of the smallest of m p-values. The family-wise error is
//! then at most α for independent (and for positively dependent two-sided
//! normal) tests. The one implementation, used by `check` and the tests.

/// Per-test level for `m` tests at family-wise level `alpha`:
/// 1 − (1 − α)^(1/m) (α itself for m = 0).
pub fn level(alpha: f64, m: usize) -> f64 {
    if m == 0 {
        return alpha;
    }
    // -expm1(ln(1-α)/m) is accurate for tiny levels
    -((1.0 - alpha).ln() / m as f64).exp_m1()
}

/// Šidák-adjusted p-value of the smallest of `m` p-values: 1 − (1 − p)^m.
pub fn adjust(p: f64, m: usize) -> f64 {
    if p <= 0.0 {
        return 0.0;
    }
    (-(m as f64 * (-p).ln_1p()).exp_m1()).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_closed_form() {
        let l = level(0.01, 1000);
        assert!((adjust(l, 1000) - 0.01).abs() < 1e-12);
        assert!((level(0.01, 1) - 0.01).abs() < 1e-15);
        let a = level(0.01, 10);
        assert!((1.0 - (1.0 - a).powi(10) - 0.01).abs() < 1e-12);
        assert!(a > 0.01 / 10.0, "Šidák is less strict than Bonferroni");
    }
}
