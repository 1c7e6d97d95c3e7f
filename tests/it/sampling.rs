//! Goodness-of-fit tests of every warp in `mislab::sampling` against its
//! density, with negative controls that the same machinery must reject.
//!
//! Significance: family-wise α = 0.01 over the `M_TESTS` chi-square tests
//! that must pass, Šidák-corrected per test; negative controls must give
//! p below that same per-test level. Fixed seeds throughout.
//! Run with `--nocapture` to see the p-values.

use crate::common;

use mislab::math::{Vec2, Vec3, PI};
use mislab::sampling::*;
use mislab::stats::chi2::{direction_gof, sidak, square_gof, GofResult};

/// Family-wise significance level of this file.
const ALPHA: f64 = 0.01;
/// Number of chi-square tests in this file that must pass.
const M_TESTS: usize = 13;
/// Samples per direction test (80 × 160 cells over θ × φ).
const N: usize = 1_000_000;
const THETA_BINS: usize = 80;
const PHI_BINS: usize = 160;

fn level() -> f64 {
    sidak(ALPHA, M_TESTS)
}

fn accept(name: &str, r: &GofResult) {
    common::gof_accept(name, r, level());
}

fn reject(name: &str, r: &GofResult) {
    common::gof_reject(name, r, level());
}

fn dir_gof(seed: u64, sample: impl Fn(Vec2) -> Vec3, pdf: impl Fn(Vec3) -> f64) -> GofResult {
    direction_gof(
        N,
        THETA_BINS,
        PHI_BINS,
        seed,
        |r| Some(sample(r.next_2d())),
        pdf,
    )
}

#[test]
fn hemisphere_and_sphere_warps() {
    let r = dir_gof(1, cosine_hemisphere, |w| cosine_hemisphere_pdf(w.z) as f64);
    accept("cosine_hemisphere", &r);
    let upper = |w: Vec3| {
        if w.z > 0.0 {
            uniform_hemisphere_pdf() as f64
        } else {
            0.0
        }
    };
    accept("uniform_hemisphere", &dir_gof(2, uniform_hemisphere, upper));
    accept(
        "uniform_sphere",
        &dir_gof(3, uniform_sphere, |_| uniform_sphere_pdf() as f64),
    );
    // Negative control: cosine-weighted samples claimed uniform.
    reject(
        "cosine samples vs uniform pdf",
        &dir_gof(4, cosine_hemisphere, upper),
    );
    // Negative controls: a density off by a small factor, both ways (the
    // 3 % deficit shows in the missing-sample cell, the 5 % excess in
    // every cell).
    let s = |f: f64| move |_: Vec3| f * uniform_sphere_pdf() as f64;
    reject(
        "uniform sphere pdf x 0.97",
        &dir_gof(5, uniform_sphere, s(0.97)),
    );
    reject(
        "uniform sphere pdf x 1.05",
        &dir_gof(6, uniform_sphere, s(1.05)),
    );
}

#[test]
fn cone_warp() {
    for (k, cos_max) in [0.93f32, 0.3, -0.6].into_iter().enumerate() {
        let pdf = move |w: Vec3| {
            if w.z >= cos_max {
                uniform_cone_pdf(cos_max) as f64
            } else {
                0.0
            }
        };
        let r = dir_gof(10 + k as u64, |u| uniform_cone(u, cos_max), pdf);
        accept(&format!("uniform_cone cos_max={cos_max}"), &r);
    }
    // Negative control: the cone sampled with a slightly narrower aperture.
    let pdf = |w: Vec3| {
        if w.z >= 0.3 {
            uniform_cone_pdf(0.3) as f64
        } else {
            0.0
        }
    };
    reject(
        "cone 0.32 vs pdf 0.3",
        &dir_gof(13, |u| uniform_cone(u, 0.32), pdf),
    );
    assert_eq!(uniform_cone_pdf(1.0), 0.0);
}

#[test]
fn power_cosine_warp() {
    for (k, n) in [0.0f32, 3.0, 90.0, 1000.0].into_iter().enumerate() {
        let r = dir_gof(
            20 + k as u64,
            |u| power_cosine(u, n),
            |w| power_cosine_pdf(w.z, n) as f64,
        );
        accept(&format!("power_cosine n={n}"), &r);
    }
    // Negative control: exponent 20 sampled, exponent 22 claimed.
    let r = dir_gof(
        30,
        |u| power_cosine(u, 20.0),
        |w| power_cosine_pdf(w.z, 22.0) as f64,
    );
    reject("power_cosine n=20 vs pdf n=22", &r);
    // u = 0 must not land on the horizon (where the density is zero).
    assert!(power_cosine(Vec2::ZERO, 90.0).z > 0.5);
}

#[test]
fn disk_and_triangle_warps() {
    // Disk [-1,1]² → unit square; density 1/π on the disk, 4/π on the square.
    let to_sq = |p: Vec2| (p + Vec2::ONE) * 0.5;
    let disk_pdf = |q: Vec2| {
        let p = q * 2.0 - Vec2::ONE;
        if p.length_squared() <= 1.0 {
            4.0 / PI as f64
        } else {
            0.0
        }
    };
    let r = square_gof(
        N,
        100,
        100,
        40,
        |s| Some(to_sq(concentric_disk(s.next_2d()))),
        disk_pdf,
    );
    accept("concentric_disk", &r);
    // Barycentrics (b0, b1): uniform on the lower-left triangle, density 2.
    let tri_pdf = |p: Vec2| if p.x + p.y <= 1.0 { 2.0 } else { 0.0 };
    let tri = |s: &mut mislab::rng::Sampler| {
        let (b0, b1) = uniform_triangle(s.next_2d());
        Some(Vec2::new(b0, b1))
    };
    accept(
        "uniform_triangle",
        &square_gof(N, 100, 100, 41, tri, tri_pdf),
    );
    // Negative control: the classic wrong warp b0 = u0, b1 = u1 (1 − u0).
    let naive = |s: &mut mislab::rng::Sampler| {
        let u = s.next_2d();
        Some(Vec2::new(u.x, u.y * (1.0 - u.x)))
    };
    reject(
        "naive triangle warp",
        &square_gof(N, 100, 100, 42, naive, tri_pdf),
    );
    // Negative control: a disk sampler taking the radius uniformly.
    let bad_disk = |s: &mut mislab::rng::Sampler| {
        let u = s.next_2d();
        let (sp, cp) = (2.0 * PI * u.y).sin_cos();
        Some(to_sq(Vec2::new(u.x * cp, u.x * sp)))
    };
    reject(
        "uniform-radius disk",
        &square_gof(N, 100, 100, 43, bad_disk, disk_pdf),
    );
}

#[test]
fn distribution_1d() {
    let w = [0.5f32, 0.0, 3.0, 1.25, 0.0, 0.25, 2.0];
    let d = Distribution1D::new(&w);
    let total: f32 = w.iter().sum();
    assert!((d.total - total).abs() < 1e-6);
    let sum: f32 = (0..w.len()).map(|k| d.pmf(k)).sum();
    assert!((sum - 1.0).abs() < 1e-6);
    for (k, &wk) in w.iter().enumerate() {
        assert!((d.pmf(k) - wk / total).abs() < 1e-6, "pmf({k})");
    }
    // The index k spread uniformly over [k, k+1)/n: density n·pmf(k) on
    // the square, so square_gof with one cell per index tests the CDF
    // inversion, and `sample`'s returned probability must equal `pmf`.
    let n = w.len();
    let sample = |s: &mut mislab::rng::Sampler| {
        let (k, p) = d.sample(s.next_f32());
        assert_eq!(p, d.pmf(k));
        assert!(w[k] > 0.0, "zero-weight index sampled");
        Some(Vec2::new(
            (k as f32 + s.next_f32()) / n as f32,
            s.next_f32(),
        ))
    };
    let pdf = |p: Vec2| n as f64 * (w[((p.x * n as f32) as usize).min(n - 1)] / total) as f64;
    accept(
        "Distribution1D",
        &square_gof(200_000, n, 1, 50, sample, pdf),
    );
    // Negative control: a pmf that claims index 3 and 5 swapped.
    let mut wrong = w;
    wrong.swap(3, 5);
    let pdf_wrong =
        |p: Vec2| n as f64 * (wrong[((p.x * n as f32) as usize).min(n - 1)] / total) as f64;
    reject(
        "Distribution1D swapped",
        &square_gof(200_000, n, 1, 51, sample, pdf_wrong),
    );
}
