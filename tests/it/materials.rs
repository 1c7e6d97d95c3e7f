//! Tests of the materials diffuse, Phong, mirror, dielectric, sum and
//! coated diffuse (its loader and energy tests: `coated_diffuse`):
//! chi-square goodness of fit of `sample` against `pdf`, consistency of
//! `sample` with `pdf`/`eval`, directional albedo against Monte Carlo,
//! reciprocity, and the delta lobes' geometry and energy.
//!
//! Significance: family-wise α = 0.01 over the `M_TESTS` chi-square tests
//! that must pass (Šidák-corrected per test); negative controls must be
//! rejected at that same per-test level. Albedo checks use a z-test with a
//! 4.5σ tolerance (two-sided p ≈ 7e-6 each). Fixed seeds throughout.
//! Run with `--nocapture` to see the p-values.

use crate::common;
use common::wo_at;

use glam::DVec3;
use mislab::material::dielectric::fresnel_dielectric;
use mislab::material::phong::phong_albedo;
use mislab::material::{coated_diffuse, Bsdf, Dielectric, Diffuse, Mirror, Mode, Phong, Sum};
use mislab::math::{Rgb, Vec2, Vec3};
use mislab::rng::Sampler;
use mislab::stats::chi2::{sidak, GofResult};

const ALPHA: f64 = 0.01;
/// Chi-square tests in this file that must pass.
const M_TESTS: usize = 19;
const N: usize = 1_000_000;

fn level() -> f64 {
    sidak(ALPHA, M_TESTS)
}

fn gof(m: &dyn Bsdf, wo: Vec3, seed: u64, pdf: &dyn Fn(Vec3) -> f64) -> GofResult {
    common::bsdf_gof(m, wo, N, seed, pdf)
}

fn accept(name: &str, r: &GofResult) {
    common::gof_accept(name, r, level());
}

fn reject(name: &str, r: &GofResult) {
    common::gof_reject(name, r, level());
}

fn check_material_gof(name: &str, m: &dyn Bsdf, wo: Vec3, seed: u64) {
    let r = gof(m, wo, seed, &|wi| m.pdf(wo, wi) as f64);
    accept(&format!("{name} wo.z={:.3}", wo.z), &r);
}

fn diffuse_phong_sum() -> Sum {
    Sum::new(vec![
        Box::new(Diffuse::new(Rgb::new(0.5, 0.3, 0.2))),
        Box::new(Phong::new(Rgb::splat(0.4), 30.0)),
    ])
}

#[test]
fn diffuse_gof() {
    let d = Diffuse::new(Rgb::new(0.8, 0.5, 0.2));
    for (k, deg) in [0.0f32, 60.0, -35.0].into_iter().enumerate() {
        check_material_gof("diffuse", &d, wo_at(deg), 100 + k as u64);
    }
    // Negative control: the density off by a small factor (3 %).
    let wo = wo_at(20.0);
    let r = gof(&d, wo, 110, &|wi| 1.03 * d.pdf(wo, wi) as f64);
    reject("diffuse pdf x 1.03", &r);
}

#[test]
fn phong_gof() {
    // 9 tests: exponents 1, 10, 90 at three outgoing directions (one from
    // below, for two-sidedness; the grazing one loses much lobe mass).
    let mut seed = 200;
    for n in [1.0f32, 10.0, 90.0] {
        let p = Phong::new(Rgb::splat(0.9), n);
        for deg in [0.0f32, -40.0, 78.0] {
            check_material_gof(&format!("phong n={n}"), &p, wo_at(deg), seed);
            seed += 1;
        }
    }
    // Negative control: samples of n = 20 against the pdf of n = 24.
    let (p20, p24) = (Phong::new(Rgb::ONE, 20.0), Phong::new(Rgb::ONE, 24.0));
    let wo = wo_at(30.0);
    reject(
        "phong n=20 vs pdf n=24",
        &gof(&p20, wo, 300, &|wi| p24.pdf(wo, wi) as f64),
    );
    // Negative control: the lobe pdf without the horizon loss, i.e. a pdf
    // renormalised over the upper hemisphere (as if no sample were lost).
    let p = Phong::new(Rgb::ONE, 10.0);
    let wo = wo_at(70.0);
    let lost = {
        let mut s = Sampler::new(&[301]);
        let k = 200_000;
        let none = (0..k)
            .filter(|_| p.sample(wo, 0.5, s.next_2d(), Mode::Radiance).is_none())
            .count();
        none as f64 / k as f64
    };
    println!("phong n=10 at 70°: lost lobe fraction {lost:.4}");
    assert!(lost > 0.05);
    let renorm = 1.0 / (1.0 - lost);
    reject(
        "phong pdf renormalised",
        &gof(&p, wo, 302, &|wi| renorm * p.pdf(wo, wi) as f64),
    );
}

#[test]
fn sum_gof() {
    let s = diffuse_phong_sum();
    for (k, deg) in [20.0f32, -65.0].into_iter().enumerate() {
        check_material_gof("sum diffuse+phong", &s, wo_at(deg), 400 + k as u64);
    }
    // Sum of two Phong lobes of very different exponents.
    let s2 = Sum::new(vec![
        Box::new(Phong::new(Rgb::splat(0.3), 5.0)),
        Box::new(Phong::new(Rgb::splat(0.6), 200.0)),
    ]);
    check_material_gof("sum phong5+phong200", &s2, wo_at(45.0), 402);
    // Negative control: the mixture with equal lobe probabilities claimed.
    let wo = wo_at(20.0);
    let equal = |wi: Vec3| 0.5 * (s.lobes[0].pdf(wo, wi) + s.lobes[1].pdf(wo, wi)) as f64;
    reject("sum with 50/50 mixture pdf", &gof(&s, wo, 403, &equal));
}

#[test]
fn coated_diffuse_gof() {
    // 4 tests: coat roughness 0.1 and 0.5, wo from above and below.
    let mut seed = 450;
    for alpha in [0.1f32, 0.5] {
        let m = coated_diffuse(Rgb::new(0.7, 0.4, 0.2), alpha, 1.5);
        for deg in [10.0f32, -60.0] {
            // 500 000 samples (≈ 78 per cell) to keep the test cheap
            let wo = wo_at(deg);
            let r = common::bsdf_gof(&m, wo, 500_000, seed, &|wi| m.pdf(wo, wi) as f64);
            accept(&format!("coated diffuse a={alpha} wo.z={:.3}", wo.z), &r);
            seed += 1;
        }
    }
    // Negative control: the lobe mixture with equal probabilities claimed.
    let m = coated_diffuse(Rgb::new(0.7, 0.4, 0.2), 0.1, 1.5);
    let wo = wo_at(10.0);
    let equal = |wi: Vec3| 0.5 * (m.lobes[0].pdf(wo, wi) + m.lobes[1].pdf(wo, wi)) as f64;
    let r = common::bsdf_gof(&m, wo, 500_000, 460, &equal);
    reject("coated diffuse with 50/50 mixture pdf", &r);
}

/// All non-delta materials of the tests, by name.
fn glossy_materials() -> Vec<(&'static str, Box<dyn Bsdf>)> {
    vec![
        ("diffuse", Box::new(Diffuse::new(Rgb::new(0.8, 0.5, 0.2)))),
        (
            "phong n=1",
            Box::new(Phong::new(Rgb::new(0.9, 0.6, 0.3), 1.0)),
        ),
        (
            "phong n=10",
            Box::new(Phong::new(Rgb::new(0.9, 0.6, 0.3), 10.0)),
        ),
        (
            "phong n=90",
            Box::new(Phong::new(Rgb::new(0.9, 0.6, 0.3), 90.0)),
        ),
        ("sum", Box::new(diffuse_phong_sum())),
        (
            "coated diffuse",
            Box::new(coated_diffuse(Rgb::new(0.8, 0.5, 0.2), 0.3, 1.5)),
        ),
    ]
}

#[test]
fn sample_agrees_with_pdf_and_eval() {
    let mut r = Sampler::new(&[500]);
    for (name, m) in glossy_materials() {
        for deg in [0.0f32, 30.0, -55.0, 85.0] {
            let wo = wo_at(deg);
            for mode in [Mode::Radiance, Mode::Importance] {
                for _ in 0..2000 {
                    let Some(s) = m.sample(wo, r.next_f32(), r.next_2d(), mode) else {
                        continue;
                    };
                    assert!(
                        !s.delta && s.pdf > 0.0 && s.pdf.is_finite(),
                        "{name}: {s:?}"
                    );
                    assert!((s.wi.length() - 1.0).abs() < 1e-4, "{name}: wi not unit");
                    assert!(s.wi.z * wo.z > 0.0, "{name}: wi on the wrong side");
                    let p = m.pdf(wo, s.wi);
                    assert!(
                        (p - s.pdf).abs() <= 1e-5 * p.max(1.0),
                        "{name}: pdf {p} vs {}",
                        s.pdf
                    );
                    let f = m.eval(wo, s.wi, mode);
                    assert!(
                        (f - s.f).abs().max_element() <= 1e-5 * f.max_element().max(1.0),
                        "{name}: f"
                    );
                }
            }
            // Opposite side: zero value and density.
            let below = Vec3::new(0.3, 0.1, -wo.z.signum() * 0.9).normalize();
            assert_eq!(m.eval(wo, below, Mode::Radiance), Rgb::ZERO, "{name}");
            assert_eq!(m.pdf(wo, below), 0.0, "{name}");
        }
    }
}

/// Mean and standard error per channel of samples accumulated in f64.
#[derive(Default)]
struct Acc {
    sum: DVec3,
    sum2: DVec3,
    n: usize,
}

impl Acc {
    fn add(&mut self, x: Rgb) {
        let x = x.as_dvec3();
        self.sum += x;
        self.sum2 += x * x;
        self.n += 1;
    }
    fn mean_se(&self) -> (Rgb, Rgb) {
        let n = self.n as f64;
        let mean = self.sum / n;
        let var = (self.sum2 / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0));
        (mean.as_vec3(), (var / n).map(f64::sqrt).as_vec3())
    }
}

/// Monte Carlo estimate of ∫ f |cos θi| dωi by the material's own sampler
/// (f|cos|/pdf, zero for lost samples), with its standard error, per channel.
fn mc_albedo(m: &dyn Bsdf, wo: Vec3, n: usize, seed: u64) -> (Rgb, Rgb) {
    let mut r = Sampler::new(&[seed]);
    let mut acc = Acc::default();
    for _ in 0..n {
        match m.sample(wo, r.next_f32(), r.next_2d(), Mode::Radiance) {
            Some(s) => acc.add(s.f * s.wi.z.abs() / s.pdf),
            None => acc.add(Rgb::ZERO),
        }
    }
    acc.mean_se()
}

/// Same integral by uniform hemisphere sampling (independent of `sample`).
fn mc_albedo_uniform(m: &dyn Bsdf, wo: Vec3, n: usize, seed: u64) -> (Rgb, Rgb) {
    let mut r = Sampler::new(&[seed]);
    let mut acc = Acc::default();
    for _ in 0..n {
        let mut wi = mislab::sampling::uniform_hemisphere(r.next_2d());
        wi.z *= wo.z.signum();
        acc.add(m.eval(wo, wi, Mode::Radiance) * wi.z.abs() * (2.0 * std::f32::consts::PI));
    }
    acc.mean_se()
}

/// |a − b| ≤ 4.5 σ + `table_tol`, per channel: 4.5 standard errors of the
/// estimate (two-sided p ≈ 7e-6 per comparison, 50 comparisons) plus the
/// Phong table's interpolation allowance.
fn close(a: Rgb, b: Rgb, se: Rgb, table_tol: f32) -> bool {
    ((a - b).abs() - (se * 4.5 + Rgb::splat(table_tol))).max_element() <= 0.0
}

#[test]
fn albedo_matches_monte_carlo() {
    // Allowance for the 64-entry Phong table's linear interpolation, checked
    // deterministically against the quadrature first (measured: ≤ 1.2e-4
    // for n ≤ 90, ≤ 9e-4 for n = 10⁴).
    const TABLE_TOL: f32 = 1e-3;
    for n in [0.0f32, 1.0, 10.0, 90.0, 1000.0, 10000.0] {
        let p = Phong::new(Rgb::ONE, n);
        for i in 0..=500 {
            let c = i as f32 / 500.0;
            let wo = Vec3::new((1.0 - c * c).sqrt(), 0.0, c);
            let exact = phong_albedo(n as f64, wo.z as f64) as f32;
            assert!(
                (p.albedo(wo).x - exact).abs() < TABLE_TOL,
                "table n={n} cos={c}"
            );
        }
    }
    // Closed forms: n = 0 gives a = (1 + cos θo)/2 (a half-space of the
    // hemisphere at grazing); any n gives a = 1 at normal incidence.
    for c in [0.0, 0.3, 0.8] {
        assert!((phong_albedo(0.0, c) - 0.5 * (1.0 + c)).abs() < 1e-6);
    }
    assert!((phong_albedo(90.0, 1.0) - 1.0).abs() < 1e-6);
    let mut seed = 600;
    for (name, m) in glossy_materials() {
        for deg in [0.0f32, 30.0, -55.0, 75.0, 88.0] {
            let wo = wo_at(deg);
            let a = m.albedo(wo);
            let (est, se) = mc_albedo(m.as_ref(), wo, 200_000, seed);
            let (est_u, se_u) = mc_albedo_uniform(m.as_ref(), wo, 200_000, seed + 1);
            seed += 2;
            println!(
                "{name} θo={deg}: albedo {:.5}, MC(sample) {:.5} ± {:.5}, MC(uniform) {:.5} ± {:.5}",
                a.x, est.x, se.x, est_u.x, se_u.x
            );
            assert!(
                close(a, est, se, TABLE_TOL),
                "{name} θo={deg}: {a} vs {est} ± {se}"
            );
            assert!(
                close(a, est_u, se_u, TABLE_TOL),
                "{name} θo={deg}: {a} vs {est_u} ± {se_u}"
            );
        }
    }
    // Negative control: the naive Phong albedo ρ_s (ignoring the lobe mass
    // lost below the horizon) must fail the same test at grazing θo.
    let p = Phong::new(Rgb::splat(0.9), 10.0);
    let wo = wo_at(75.0);
    let (est, se) = mc_albedo(&p, wo, 200_000, 700);
    println!(
        "negative control: naive albedo 0.9 vs MC {:.4} ± {:.4}",
        est.x, se.x
    );
    assert!(!close(Rgb::splat(0.9), est, se, TABLE_TOL));
}

#[test]
fn reciprocity() {
    let mut r = Sampler::new(&[800]);
    for (name, m) in glossy_materials() {
        for _ in 0..5000 {
            let a = mislab::sampling::uniform_sphere(r.next_2d());
            let b = mislab::sampling::uniform_sphere(r.next_2d());
            let (fab, fba) = (m.eval(a, b, Mode::Radiance), m.eval(b, a, Mode::Radiance));
            let tol = 1e-4 * fab.max_element().max(1.0);
            assert!(
                (fab - fba).abs().max_element() <= tol,
                "{name}: f({a},{b}) = {fab} vs {fba}"
            );
        }
    }
}

#[test]
fn mirror_reflects_with_its_reflectance() {
    let m = Mirror::new(Rgb::new(0.9, 0.5, 0.1));
    for deg in [0.0f32, 33.0, -60.0, 89.0] {
        let wo = wo_at(deg);
        let s = m
            .sample(wo, 0.3, Vec2::new(0.2, 0.9), Mode::Radiance)
            .unwrap();
        assert!(s.delta && s.pdf == 1.0);
        assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
        // The reflected direction makes the same angle with the normal.
        assert!((s.wi.z - wo.z).abs() < 1e-7 && (s.wi + wo).cross(Vec3::Z).length() < 1e-6);
        let weight = s.f * s.wi.z.abs() / s.pdf;
        assert!((weight - m.reflectance).abs().max_element() < 1e-5);
        assert_eq!(m.eval(wo, s.wi, Mode::Radiance), Rgb::ZERO);
        assert_eq!(m.pdf(wo, s.wi), 0.0);
    }
    assert!(m
        .sample(Vec3::X, 0.5, Vec2::splat(0.5), Mode::Radiance)
        .is_none());
}

#[test]
fn dielectric_fresnel_snell_and_energy() {
    let eta = 1.5f32;
    let d = Dielectric::new(eta);
    // Normal incidence: F = ((η − 1)/(η + 1))² = 0.04; a known oblique value.
    assert!((fresnel_dielectric(1.0, eta) - 0.04).abs() < 1e-6);
    let f45 = fresnel_dielectric(45f32.to_radians().cos(), eta);
    assert!((f45 - 0.050_23).abs() < 2e-4, "F(45°) = {f45}");
    // Brewster angle: the parallel part vanishes, F = r_⊥²/2.
    let tb = eta.atan();
    let (ci, ct) = (tb.cos(), (1.0 - tb.sin().powi(2) / (eta * eta)).sqrt());
    let r_perp = (ci - eta * ct) / (ci + eta * ct);
    assert!((fresnel_dielectric(ci, eta) - 0.5 * r_perp * r_perp).abs() < 1e-6);
    // Critical angle from inside: sin θc = 1/η.
    let crit = (1.0 / eta).asin().to_degrees();
    for deg in [
        0.0f32,
        20.0,
        45.0,
        70.0,
        89.0,
        -10.0,
        -30.0,
        -(crit - 0.5),
        -(crit + 0.5),
        -80.0,
    ] {
        let wo = wo_at(deg);
        let (eta_i, eta_t) = if wo.z > 0.0 { (1.0, eta) } else { (eta, 1.0) };
        let fr = fresnel_dielectric(wo.z, eta_t / eta_i);
        let refl = d
            .sample(wo, fr * 0.5, Vec2::ZERO, Mode::Importance)
            .unwrap();
        let refr = d.sample(wo, 0.5 * (1.0 + fr), Vec2::ZERO, Mode::Importance);
        // Reflection: mirror direction, weight 1, probability F.
        assert!(refl.delta && (refl.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
        assert!((refl.pdf - fr).abs() < 1e-6);
        assert!((refl.f.x * refl.wi.z.abs() / refl.pdf - 1.0).abs() < 1e-5);
        let tir = deg < 0.0 && deg.abs() > crit;
        if tir {
            assert_eq!(fr, 1.0, "TIR at {deg}°");
            let s = d.sample(wo, 0.999_999, Vec2::ZERO, Mode::Radiance).unwrap();
            assert!(s.wi.z * wo.z > 0.0 && (s.pdf - 1.0).abs() < 1e-6);
            continue;
        }
        let t = refr.expect("refraction");
        // R + T = 1.
        assert!((refl.pdf + t.pdf - 1.0).abs() < 1e-6, "R + T at {deg}°");
        // Snell: η_i sin θi = η_t sin θt, the refracted ray on the other side
        // and in the plane of incidence.
        let (si, st) = ((1.0 - wo.z * wo.z).sqrt(), (1.0 - t.wi.z * t.wi.z).sqrt());
        assert!((eta_i * si - eta_t * st).abs() < 1e-5, "Snell at {deg}°");
        assert!(t.wi.z * wo.z < 0.0 && (t.wi.length() - 1.0).abs() < 1e-5);
        assert!(
            Vec2::new(wo.x, wo.y)
                .perp_dot(Vec2::new(t.wi.x, t.wi.y))
                .abs()
                < 1e-6
        );
        assert!(Vec2::new(wo.x, wo.y).dot(Vec2::new(t.wi.x, t.wi.y)) <= 0.0);
        // Energy: importance weight 1; radiance weight (η_i/η_t)².
        assert!((t.f.x * t.wi.z.abs() / t.pdf - 1.0).abs() < 1e-5);
        let tr = d
            .sample(wo, 0.5 * (1.0 + fr), Vec2::ZERO, Mode::Radiance)
            .unwrap();
        let expect = (eta_i / eta_t).powi(2);
        assert!(
            (tr.f.x * tr.wi.z.abs() / tr.pdf - expect).abs() < 1e-5,
            "1/η² at {deg}°"
        );
        // Reversibility: refracting the refracted direction gives back wo.
        let back_fr = fresnel_dielectric(t.wi.z, eta_i / eta_t);
        let back = d
            .sample(t.wi, 0.5 * (1.0 + back_fr), Vec2::ZERO, Mode::Importance)
            .unwrap();
        assert!((back.wi - wo).length() < 1e-4, "reversibility at {deg}°");
        let dfr = (back_fr - fr).abs();
        println!("Fresnel at {deg}°: {fr:.6}, from the refracted side {back_fr:.6}");
        assert!(dfr < 1e-4, "Fresnel symmetric at {deg}°: {fr} vs {back_fr}");
        // Expected importance throughput over the lobe choice: R·1 + T·1 = 1.
    }
    assert_eq!(d.albedo(Vec3::Z), Rgb::ONE);
    assert_eq!(d.pdf(Vec3::Z, -Vec3::Z), 0.0);
    assert!(d.sample(Vec3::X, 0.5, Vec2::ZERO, Mode::Radiance).is_none());
}

/// `eval_pdf` and `pdf_albedo` are the separate calls to the bit (the
/// connections and walks use them instead of `eval`, `pdf`, `albedo`), for
/// every material of every built-in scene and of this file, on random
/// direction pairs of both sides, both modes. Negative control: a pair of
/// different directions is caught by the same comparison.
#[test]
fn fused_calls_are_the_separate_calls_bit_for_bit() {
    let mut mats: Vec<(String, Box<dyn Bsdf>)> = glossy_materials()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    for (scene_name, _) in mislab::scene::builtin::BUILTIN_SCENES {
        let scene = mislab::scene::builtin::builtin(scene_name).unwrap();
        for (k, m) in scene.materials.into_iter().enumerate() {
            mats.push((format!("{scene_name} #{k} {}", m.name()), m));
        }
    }
    let bits = |f: Rgb, p: f32| [f.x.to_bits(), f.y.to_bits(), f.z.to_bits(), p.to_bits()];
    let mut r = Sampler::new(&[77]);
    let mut dir = || {
        let (u, v) = (r.next_2d(), r.next_f32());
        let z = 2.0 * u.x - 1.0;
        let s = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * u.y;
        // a few exactly grazing directions too
        let z = if v < 0.02 { 0.0 } else { z };
        Vec3::new(s * phi.cos(), s * phi.sin(), z).normalize()
    };
    let (mut checked, mut caught) = (0, 0);
    for (name, m) in &mats {
        for _ in 0..3000 {
            let (wo, wi) = (dir(), dir());
            for mode in [Mode::Radiance, Mode::Importance] {
                let (f, p) = m.eval_pdf(wo, wi, mode);
                let want = bits(m.eval(wo, wi, mode), m.pdf(wo, wi));
                assert_eq!(bits(f, p), want, "{name}: eval_pdf at {wo}, {wi}");
                checked += 1;
                let other = bits(m.eval(wo, -wi, mode), m.pdf(wo, -wi));
                caught += (other != bits(f, p)) as usize;
            }
            let (p, a) = m.pdf_albedo(wo, wi);
            let want = bits(m.albedo(wo), m.pdf(wo, wi));
            assert_eq!(bits(a, p), want, "{name}: pdf_albedo at {wo}, {wi}");
        }
    }
    assert!(mats.len() >= 20, "{} materials", mats.len());
    assert!(caught > checked / 4, "control: {caught} of {checked}");
}
