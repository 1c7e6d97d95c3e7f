//! Shared helpers of the integration tests: statistics over independent
//! renders (each render's image mean is one sample).
#![allow(dead_code)]

pub mod pyramid;
pub mod reference;
pub mod store;

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and standard error of the mean.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Two-sided one-sample t-test of mean(x) = mu; returns (t, p). A sample
/// with zero spread passes only when its mean equals mu to 1e-5 relative.
pub fn t_test(x: &[f64], mu: f64) -> (f64, f64) {
    let (m, se) = mean_se(x);
    if se == 0.0 {
        let ok = (m - mu).abs() <= 1e-5 * mu.abs().max(1e-12);
        return if ok { (0.0, 1.0) } else { (f64::INFINITY, 0.0) };
    }
    let t = (m - mu) / se;
    let dist = StudentsT::new(0.0, 1.0, x.len() as f64 - 1.0).unwrap();
    (t, 2.0 * (1.0 - dist.cdf(t.abs())))
}

/// Welch's two-sample t-test of equal means; returns (t, two-sided p).
/// Two samples without spread pass only if their means are equal.
pub fn welch(x: &[f64], y: &[f64]) -> (f64, f64) {
    let (mx, sx) = mean_se(x);
    let (my, sy) = mean_se(y);
    let v = sx * sx + sy * sy;
    if v == 0.0 {
        return if mx == my {
            (0.0, 1.0)
        } else {
            (f64::INFINITY, 0.0)
        };
    }
    let t = (mx - my) / v.sqrt();
    // Welch–Satterthwaite degrees of freedom.
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    let df = v * v / (sx.powi(4) / (nx - 1.0) + sy.powi(4) / (ny - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).unwrap();
    (t, 2.0 * (1.0 - dist.cdf(t.abs())))
}

/// Šidák-corrected per-test level for m tests at family-wise alpha.
#[allow(unused_imports)]
pub use mislab::stats::sidak::level as sidak;

/// Mean of an image over pixels and channels.
pub fn image_mean(img: &mislab::image::Image) -> f64 {
    let m = img.mean();
    (m[0] + m[1] + m[2]) / 3.0
}

/// Asserts that a goodness-of-fit test accepts at `level` (and that every
/// sample was valid), printing its figures.
pub fn gof_accept(name: &str, r: &mislab::stats::chi2::GofResult, level: f64) {
    println!(
        "{name}: X2 = {:.1}, dof = {}, p = {:.4}, pooled = {}, integral = {:.5}",
        r.statistic, r.dof, r.p_value, r.pooled_cells, r.integral
    );
    assert_eq!(r.invalid_samples, 0, "{name}: invalid samples");
    assert!(
        r.passes(level),
        "{name}: rejected at per-test level {level:.2e}: {r:?}"
    );
}

/// Asserts that a negative control is rejected at `level`.
pub fn gof_reject(name: &str, r: &mislab::stats::chi2::GofResult, level: f64) {
    println!(
        "negative control {name}: X2 = {:.1}, dof = {}, p = {:.3e}",
        r.statistic, r.dof, r.p_value
    );
    assert!(
        !r.passes(level),
        "negative control {name} was not rejected: {r:?}"
    );
}

/// Outgoing direction at polar angle `deg` (negative: below the surface),
/// azimuth 0.7 rad, for the material tests.
pub fn wo_at(deg: f32) -> mislab::math::Vec3 {
    let w = mislab::math::spherical_direction(deg.abs().to_radians().cos(), 0.7);
    if deg < 0.0 {
        mislab::math::Vec3::new(w.x, w.y, -w.z)
    } else {
        w
    }
}

/// χ² goodness of fit of `m.sample` (radiance mode) at `wo` against `pdf`:
/// `n` samples on the 80×160 direction grid of `direction_gof`.
pub fn bsdf_gof(
    m: &dyn mislab::material::Bsdf,
    wo: mislab::math::Vec3,
    n: usize,
    seed: u64,
    pdf: &dyn Fn(mislab::math::Vec3) -> f64,
) -> mislab::stats::chi2::GofResult {
    mislab::stats::chi2::direction_gof(
        n,
        80,
        160,
        seed,
        |r| {
            m.sample(
                wo,
                r.next_f32(),
                r.next_2d(),
                mislab::material::Mode::Radiance,
            )
            .map(|s| s.wi)
        },
        pdf,
    )
}
