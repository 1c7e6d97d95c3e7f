//! The power of `check`: the minimum detectable bias (MDB) of a test unit.
//!
//! A two-sided test at level a of a difference with standard error SE and
//! ν degrees of freedom rejects a true relative bias δ of a mean m with
//! probability ≥ `DETECTION_POWER` (0.8) once
//!
//!   δ ≥ δ_min = (q_{1−a/2} + q_{0.8}) · SE / |m|,
//!
//! q the quantiles of Student's t with ν dof (of the normal law for
//! ν = ∞): the shifted-t approximation of the non-central t power, which
//! ignores the far tail on the other side (a probability below a/2). a
//! is the unit's level after the multiplicity correction (its group's
//! Šidák level, `report::Group::level`), SE the one the unit's
//! t-statistic divided by (`welch::TTest::se`). So δ_min says what a PASS
//! rules out: a bias of that size in that unit would have failed the
//! check about four times in five. The unit test below checks the formula
//! against a simulated t-test: the shifted-t approximation is slightly
//! optimistic at few degrees of freedom (measured power 0.79 at ν = 15
//! and a = 0.01, 0.76 at ν = 7 and a = 0.001; exact in the normal limit).

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// The power at which the detectable bias is stated.
pub const DETECTION_POWER: f64 = 0.8;

/// Default threshold on a strategy's or estimator's smallest detectable
/// bias above which it is reported "not tested" (`CheckConfig::max_mdb`).
pub const DEFAULT_MAX_MDB: f64 = 0.02;

/// The q-quantile of Student's t with ν dof (normal for ν = ∞ or > 1e6;
/// ν below 1 is clamped to 1, as in `welch::two_sided_p`).
pub fn t_quantile(q: f64, dof: f64) -> f64 {
    if !dof.is_finite() || dof > 1e6 {
        Normal::new(0.0, 1.0).unwrap().inverse_cdf(q)
    } else {
        StudentsT::new(0.0, 1.0, dof.max(1.0))
            .unwrap()
            .inverse_cdf(q)
    }
}

/// The smallest absolute difference a two-sided test at `level` with
/// standard error `se` and `dof` degrees of freedom detects with power
/// `power`: (q_{1−level/2} + q_{power}) · se.
pub fn detectable_difference(se: f64, dof: f64, level: f64, power: f64) -> f64 {
    (t_quantile(1.0 - level / 2.0, dof) + t_quantile(power, dof)) * se
}

/// The relative minimum detectable bias δ_min = detectable_difference / |mean|
/// at `DETECTION_POWER`; None when the mean is zero or a figure is not finite.
pub fn detectable_bias(se: f64, dof: f64, level: f64, mean: f64) -> Option<f64> {
    let d = detectable_difference(se, dof, level, DETECTION_POWER) / mean.abs();
    (mean != 0.0 && d.is_finite()).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::welch::two_sided_p;
    use rand::{Rng, SeedableRng};

    /// Uniform in [0, 1) with 53 random bits.
    fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
        (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// A standard normal deviate (Box–Muller).
    fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
        let u = 1.0 - uniform(rng);
        let v = uniform(rng);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Simulates the one-sample t-test of R normal samples (mean m(1+δ),
    /// sd σ) against the known m, at `level`, with δ = δ_min computed from
    /// the true standard error σ/√R and ν = R − 1: the rejection rate must
    /// be 0.8 up to the Monte Carlo error (4000 trials: sd 0.0063) and the
    /// shifted-t approximation's own error (−0.045 at ν = 7): within ±0.06.
    /// A bias of δ_min/2 (the negative control) is detected far less often.
    #[test]
    fn detectable_bias_has_power_0_8_in_a_simulated_t_test() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(15);
        let (m, sigma) = (2.0, 0.5);
        for (runs, level) in [(16usize, 0.01), (8, 1e-3), (64, 1e-5)] {
            let se = sigma / (runs as f64).sqrt();
            let nu = (runs - 1) as f64;
            let delta = detectable_bias(se, nu, level, m).unwrap();
            let rate = |d: f64, rng: &mut Xoshiro256PlusPlus| {
                let trials = 4000;
                let mut hits = 0;
                for _ in 0..trials {
                    let xs: Vec<f64> = (0..runs)
                        .map(|_| m * (1.0 + d) + sigma * gauss(rng))
                        .collect();
                    let mean = xs.iter().sum::<f64>() / runs as f64;
                    let s2 =
                        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0);
                    let t = (mean - m) / (s2 / runs as f64).sqrt();
                    if two_sided_p(t, nu) < level {
                        hits += 1;
                    }
                }
                hits as f64 / trials as f64
            };
            let at = rate(delta, &mut rng);
            let half = rate(delta / 2.0, &mut rng);
            println!("R={runs} a={level}: δ_min={delta:.4}, power {at:.3}, at δ_min/2 {half:.3}");
            assert!(
                (at - DETECTION_POWER).abs() < 0.06,
                "R={runs} a={level}: {at}"
            );
            assert!(
                half < 0.45,
                "R={runs} a={level}: δ_min/2 detected at {half}"
            );
        }
        // the normal limit: (2.5758 + 0.8416)·SE at a = 0.01
        let d = detectable_difference(1.0, f64::INFINITY, 0.01, 0.8);
        assert!((d - 3.4174).abs() < 1e-3, "{d}");
        assert!(detectable_bias(1.0, 10.0, 0.01, 0.0).is_none());
    }
}
