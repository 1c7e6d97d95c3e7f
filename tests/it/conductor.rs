//! Tests of the microfacet distributions and the rough conductor (public
//! API only): D normalisation and Smith consistency by quadrature, chi-square
//! goodness of fit of `sample` against `pdf`, `sample` against `pdf`/`eval`,
//! the albedo table against an independent Monte Carlo integral,
//! reciprocity, Fresnel limits, a white furnace (F ≡ 1), NaN guards, and
//! negative controls that the same machinery must reject.
//!
//! Significance: family-wise α = 0.01 over the `M_TESTS` statistical tests
//! of this file (chi-square tests and per-channel albedo z-tests), Šidák-
//! corrected per test; negative controls must be rejected at that same
//! per-test level. Fixed seeds throughout; `--nocapture` prints p-values.
//!
//! Narrow lobes (α ≤ 0.05): a histogram over (θ, φ) of fixed resolution
//! cannot resolve a lobe a few hundredths of a radian wide (nearly all
//! samples land in a handful of cells, so the test has almost no power).
//! They are chi-square tested in a *stretched* space instead: wi is rotated
//! so that the mirror direction of wo is the pole and then mapped by
//! w ↦ normalize(k x, k y, z) with k = 1/(4α), which spreads the lobe over
//! tens of degrees; the claimed density is transformed with the exact
//! Jacobian |det M| / |M w|³ of that map. They are also covered by the
//! deterministic sample/eval/pdf identities and the albedo test.

use crate::common;
use common::wo_at;

use glam::DVec3;
use mislab::material::conductor::fresnel_conductor;
use mislab::material::{Bsdf, Conductor, Microfacet, MicrofacetKind, Mode};
use mislab::math::{spherical_direction, Frame, Rgb, Vec2, Vec3, PI};
use mislab::rng::Sampler;
use mislab::stats::chi2::{direction_gof, sidak, GofResult};
use statrs::distribution::{ContinuousCDF, Normal};

use MicrofacetKind::{Beckmann, Ggx};

const FAMILY_ALPHA: f64 = 0.01;
/// Chi-square tests (18 plain + 12 stretched) and albedo z-tests
/// (2 kinds × 4 α × 3 wo × 3 channels = 72) that must pass.
const M_TESTS: usize = 18 + 12 + 72;
const N_GOF: usize = 200_000;

fn level() -> f64 {
    sidak(FAMILY_ALPHA, M_TESTS)
}

/// Gold (veach-mis plates).
fn gold(kind: MicrofacetKind, alpha: f32) -> Conductor {
    Conductor::new(
        Microfacet::new(kind, alpha),
        Rgb::new(0.200438, 0.924033, 1.102212),
        Rgb::new(3.912949, 2.452848, 2.142188),
    )
}

fn sample_wi(m: &dyn Bsdf, wo: Vec3, r: &mut Sampler) -> Option<Vec3> {
    m.sample(wo, r.next_f32(), r.next_2d(), Mode::Radiance)
        .map(|s| s.wi)
}

fn plain_gof(m: &dyn Bsdf, wo: Vec3, seed: u64, pdf: &dyn Fn(Vec3) -> f64) -> GofResult {
    direction_gof(N_GOF, 80, 160, seed, |r| sample_wi(m, wo, r), pdf)
}

/// Chi-square in the stretched space around the mirror direction of `wo`
/// (see the module doc): ω' = M ω / |M ω|, M = diag(k, k, 1) · R, and the
/// density p'(ω') = p(ω) |M ω|³ / k².
fn stretched_gof(
    m: &dyn Bsdf,
    wo: Vec3,
    k: f32,
    seed: u64,
    pdf: &dyn Fn(Vec3) -> f64,
) -> GofResult {
    let frame = Frame::from_normal(Vec3::new(-wo.x, -wo.y, wo.z));
    let fwd = move |w: Vec3| {
        let l = frame.to_local(w);
        Vec3::new(k * l.x, k * l.y, l.z)
    };
    direction_gof(
        N_GOF,
        80,
        160,
        seed,
        |r| sample_wi(m, wo, r).map(|w| fwd(w).normalize()),
        |wp| {
            let w = frame
                .to_world(Vec3::new(wp.x / k, wp.y / k, wp.z))
                .normalize();
            let mw = fwd(w).length() as f64;
            pdf(w) * mw.powi(3) / (k as f64 * k as f64)
        },
    )
}

fn accept(name: &str, r: &GofResult) {
    common::gof_accept(name, r, level());
}

fn reject(name: &str, r: &GofResult) {
    common::gof_reject(name, r, level());
}

/// 18 plain chi-square tests: both kinds, α ∈ {0.1, 0.3, 0.6}, three wo
/// (one of them below the surface: two-sidedness).
#[test]
fn chi2_sample_matches_pdf() {
    let mut seed = 100;
    for kind in [Ggx, Beckmann] {
        for alpha in [0.1, 0.3, 0.6] {
            let m = gold(kind, alpha);
            for deg in [0.0, 45.0, -75.0] {
                let wo = wo_at(deg);
                seed += 1;
                let r = plain_gof(&m, wo, seed, &|wi| m.pdf(wo, wi) as f64);
                accept(&format!("{kind:?} α={alpha} θo={deg}°"), &r);
            }
        }
    }
}

/// 12 stretched chi-square tests for the narrow lobes.
#[test]
fn chi2_narrow_lobes_stretched() {
    let mut seed = 200;
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005, 0.01, 0.05] {
            let m = gold(kind, alpha);
            for deg in [20.0, 70.0] {
                let wo = wo_at(deg);
                seed += 1;
                let r = stretched_gof(&m, wo, 0.25 / alpha, seed, &|wi| m.pdf(wo, wi) as f64);
                accept(&format!("stretched {kind:?} α={alpha} θo={deg}°"), &r);
            }
        }
    }
}

#[test]
fn chi2_negative_controls() {
    let wo = wo_at(40.0);
    // GGX samples against the Beckmann density of the same α.
    let ggx = gold(Ggx, 0.3);
    let beck = gold(Beckmann, 0.3);
    reject(
        "GGX samples vs Beckmann pdf",
        &plain_gof(&ggx, wo, 301, &|wi| beck.pdf(wo, wi) as f64),
    );
    // A density off by a constant factor.
    reject(
        "Beckmann pdf × 1.05",
        &plain_gof(&beck, wo, 302, &|wi| 1.05 * beck.pdf(wo, wi) as f64),
    );
    reject(
        "GGX pdf × 0.95",
        &plain_gof(&ggx, wo, 303, &|wi| 0.95 * ggx.pdf(wo, wi) as f64),
    );
    // The stretched test resolves a 10 % error in a narrow lobe's width.
    let narrow = gold(Ggx, 0.01);
    let wider = gold(Ggx, 0.011);
    reject(
        "stretched GGX α=0.01 samples vs α=0.011 pdf",
        &stretched_gof(&narrow, wo, 25.0, 304, &|wi| wider.pdf(wo, wi) as f64),
    );
}

/// θ(s) = atan(c s / (1 − s)) maps s ∈ (0, 1) onto [0, π/2), concentrating
/// nodes at the lobe's scale c; returns (θ, dθ/ds).
fn theta_map(s: f64, c: f64) -> (f64, f64) {
    let t = c * s / (1.0 - s);
    (t.atan(), c / ((1.0 - s) * (1.0 - s)) / (1.0 + t * t))
}

/// ∫ D(h) cos θh dωh = 1 (deterministic quadrature).
#[test]
fn d_is_normalised() {
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005f32, 0.01, 0.1, 0.3, 0.6, 1.0] {
            let md = Microfacet::new(kind, alpha);
            let n = 40_000;
            let mut acc = 0.0f64;
            for i in 0..n {
                let (t, dt) = theta_map((i as f64 + 0.5) / n as f64, alpha as f64);
                let h = Vec3::new(t.sin() as f32, 0.0, t.cos() as f32);
                acc += md.d(h) as f64 * t.cos() * t.sin() * dt;
            }
            let integral = acc * 2.0 * std::f64::consts::PI / n as f64;
            println!("{kind:?} α={alpha}: ∫D cos = {integral:.6}");
            assert!(
                (integral - 1.0).abs() < 1e-3,
                "{kind:?} α={alpha}: {integral}"
            );
        }
    }
}

/// Smith consistency of Λ with D: ∫ D_wo(h) dωh = ∫ G1(wo) max(0, wo·h)
/// D(h) / cos θo dωh = 1, i.e. `pdf_h` is a normalised density for every wo
/// (deterministic quadrature over θh × φh).
#[test]
fn visible_normal_density_is_normalised() {
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005f32, 0.05, 0.3, 1.0] {
            let md = Microfacet::new(kind, alpha);
            for deg in [0.0f32, 40.0, 75.0, 89.0] {
                let wo = wo_at(deg);
                let (nt, np) = (1500, 720);
                let mut acc = 0.0f64;
                for i in 0..nt {
                    let (t, dt) = theta_map((i as f64 + 0.5) / nt as f64, alpha as f64);
                    for j in 0..np {
                        let p = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                        let h = Vec3::new(
                            (t.sin() * p.cos()) as f32,
                            (t.sin() * p.sin()) as f32,
                            t.cos() as f32,
                        );
                        acc += md.pdf_h(wo, h) as f64 * t.sin() * dt;
                    }
                }
                let integral = acc * 2.0 * std::f64::consts::PI / (nt * np) as f64;
                println!("{kind:?} α={alpha} θo={deg}°: ∫D_wo = {integral:.5}");
                assert!(
                    (integral - 1.0).abs() < 3e-3,
                    "{kind:?} α={alpha} θo={deg}: {integral}"
                );
            }
        }
    }
}

/// `pdf()` equals `sample().pdf`, `eval()` equals `sample().f`, and the
/// sample weight f cos θi / pdf equals F(wo·h) G(wo, wi) / G1(wo) computed
/// from the distribution's own D/G terms; for every α including 0.005.
#[test]
fn sample_is_consistent_with_pdf_and_eval() {
    let mut rng = Sampler::new(&[400]);
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005f32, 0.01, 0.1, 0.3, 0.6] {
            let m = gold(kind, alpha);
            for deg in [0.0f32, 30.0, 60.0, 85.0, -20.0, -70.0] {
                let wo = wo_at(deg);
                let mut produced = 0;
                for _ in 0..2000 {
                    let Some(s) = m.sample(wo, rng.next_f32(), rng.next_2d(), Mode::Radiance)
                    else {
                        continue;
                    };
                    produced += 1;
                    assert!(!s.delta && s.wi.z * wo.z > 0.0 && (s.wi.length() - 1.0).abs() < 1e-4);
                    let p = m.pdf(wo, s.wi);
                    assert!(
                        (p - s.pdf).abs() <= 1e-4 * p,
                        "{kind:?} {alpha} {deg}: {p} vs {}",
                        s.pdf
                    );
                    let f = m.eval(wo, s.wi, Mode::Radiance);
                    assert!((f - s.f).abs().max_element() <= 1e-4 * f.max_element());
                    // Weight from the distribution's terms (upper-side frame).
                    let (o, i) = if wo.z < 0.0 { (-wo, -s.wi) } else { (wo, s.wi) };
                    let h = (o + i).normalize();
                    let md = &m.distribution;
                    let expect = m.fresnel(o.dot(h)) * (md.g(o, i) / md.g1(o));
                    let weight = s.f * s.wi.z.abs() / s.pdf;
                    let err = (weight - expect).abs().max_element();
                    assert!(
                        err < 2e-3 * expect.max_element() + 1e-6,
                        "{kind:?} {alpha} {deg}: {weight} vs {expect}"
                    );
                    assert!(weight.max_element() <= 1.0 + 1e-3);
                }
                assert!(
                    produced > 1000,
                    "{kind:?} α={alpha} θo={deg}: only {produced} samples"
                );
            }
        }
    }
}

/// Independent estimate of ∫ f cos θi dωi: h ~ D(h) cos θh (Walter et al.
/// 2007, not the visible-normal sampler of the material), wi = reflect(wo,
/// h), density D cos θh / (4 |wo·h|), f from `eval`. Returns (mean,
/// standard error) per channel.
fn albedo_mc(m: &Conductor, wo: Vec3, n: usize, seed: u64) -> (DVec3, DVec3) {
    let md = m.distribution;
    let mut rng = Sampler::new(&[seed]);
    let (mut s1, mut s2) = (DVec3::ZERO, DVec3::ZERO);
    for _ in 0..n {
        let u = rng.next_2d();
        let a2 = md.alpha * md.alpha;
        let tan2 = match md.kind {
            Ggx => a2 * u.x / (1.0 - u.x),
            Beckmann => -a2 * (1.0 - u.x).ln(),
        };
        let h = spherical_direction(1.0 / (1.0 + tan2).sqrt(), 2.0 * PI * u.y);
        let woh = wo.dot(h);
        let wi = 2.0 * woh * h - wo;
        let p = md.d(h) * h.z / (4.0 * woh.abs());
        let v = if wi.z > 0.0 && p > 0.0 {
            (m.eval(wo, wi, Mode::Radiance) * wi.z / p).as_dvec3()
        } else {
            DVec3::ZERO
        };
        s1 += v;
        s2 += v * v;
    }
    let mean = s1 / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(DVec3::ZERO) * (n as f64 / (n as f64 - 1.0));
    (mean, (var / n as f64).max(DVec3::splat(0.0)).powf(0.5))
}

/// Accuracy of the tabulated albedo as a deterministic quadrature (midpoint
/// rule on 32×32 strata plus linear interpolation in √cos θo), measured
/// ≤ 1e-3 away from grazing; added to the statistical tolerance.
const TABLE_ACCURACY: f64 = 1.5e-3;

fn albedo_z_ok(table: Rgb, mean: DVec3, se: DVec3, z: f64) -> bool {
    let d = (table.as_dvec3() - mean).abs();
    (0..3).all(|c| d[c] <= z * se[c] + TABLE_ACCURACY)
}

/// 72 z-tests: table vs independent MC, and a negative control.
#[test]
fn albedo_table_matches_monte_carlo() {
    let z = Normal::standard().inverse_cdf(1.0 - level() / 2.0);
    let mut seed = 500;
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005f32, 0.05, 0.3, 0.6] {
            let m = gold(kind, alpha);
            for deg in [0.0f32, 50.0, 75.0] {
                let wo = wo_at(deg);
                seed += 1;
                let (mean, se) = albedo_mc(&m, wo, 100_000, seed);
                let table = m.albedo(wo);
                let zs = (table.as_dvec3() - mean).abs() / se.max(DVec3::splat(1e-12));
                println!("{kind:?} α={alpha} θo={deg}°: table {table:.4} MC {mean:.4} ± {se:.5} (|z| {zs:.2})");
                assert!(
                    albedo_z_ok(table, mean, se, z),
                    "{kind:?} α={alpha} θo={deg}"
                );
                assert_eq!(m.albedo(-wo), table, "two-sided albedo");
            }
        }
    }
    // Negative control: a table 2 % too high is rejected by the same rule.
    let m = gold(Beckmann, 0.3);
    let wo = wo_at(50.0);
    let (mean, se) = albedo_mc(&m, wo, 100_000, 599);
    assert!(
        !albedo_z_ok(m.albedo(wo) * 1.02, mean, se, z),
        "albedo negative control accepted"
    );
}

#[test]
fn reciprocity() {
    let mut rng = Sampler::new(&[600]);
    for kind in [Ggx, Beckmann] {
        for alpha in [0.01f32, 0.1, 0.5] {
            let m = gold(kind, alpha);
            for _ in 0..2000 {
                let sgn = if rng.next_f32() < 0.5 { 1.0 } else { -1.0 };
                let a = spherical_direction(rng.next_f32() * sgn, 2.0 * PI * rng.next_f32());
                // wi near the mirror direction half of the time, so that the
                // lobe of narrow distributions is exercised.
                let b = if rng.next_f32() < 0.5 {
                    (Vec3::new(-a.x, -a.y, a.z) + 0.05 * (rng.next_2d() - 0.5).extend(0.0))
                        .normalize()
                } else {
                    spherical_direction(rng.next_f32() * sgn, 2.0 * PI * rng.next_f32())
                };
                let (f1, f2) = (m.eval(a, b, Mode::Radiance), m.eval(b, a, Mode::Importance));
                assert!(
                    (f1 - f2).abs().max_element() <= 1e-3 * f1.max_element() + 1e-7,
                    "{f1} vs {f2}"
                );
            }
        }
    }
}

#[test]
fn fresnel_limits() {
    let (eta, k) = (
        Rgb::new(0.200438, 0.924033, 1.102212),
        Rgb::new(3.912949, 2.452848, 2.142188),
    );
    let f0 = fresnel_conductor(1.0, eta, k);
    let normal = ((eta - 1.0) * (eta - 1.0) + k * k) / ((eta + 1.0) * (eta + 1.0) + k * k);
    assert!((f0 - normal).abs().max_element() < 1e-5, "{f0} vs {normal}");
    assert!(
        (fresnel_conductor(0.0, eta, k) - Rgb::ONE)
            .abs()
            .max_element()
            < 1e-5
    );
    // k = 0: the dielectric Fresnel equations (n = 1.5 at 45°).
    let (ci, n) = (std::f64::consts::FRAC_1_SQRT_2, 1.5f64);
    let ct = (1.0 - (1.0 - ci * ci) / (n * n)).sqrt();
    let rs = ((ci - n * ct) / (ci + n * ct)).powi(2);
    let rp = ((n * ci - ct) / (n * ci + ct)).powi(2);
    let f = fresnel_conductor(ci as f32, Rgb::splat(1.5), Rgb::ZERO);
    assert!((f.x as f64 - 0.5 * (rs + rp)).abs() < 1e-5, "{f}");
    // Purely imaginary index: total reflection at every angle.
    for c in [0.0f32, 0.3, 0.7, 1.0] {
        assert!(
            (fresnel_conductor(c, Rgb::ZERO, Rgb::ONE) - Rgb::ONE)
                .abs()
                .max_element()
                < 1e-6
        );
    }
}

/// White furnace: F ≡ 1 (η = 0 + 1i); single-scattering energy can only be
/// lost (masking, wi below the horizon), never gained.
#[test]
fn white_furnace_albedo_at_most_one() {
    for kind in [Ggx, Beckmann] {
        for alpha in [0.005f32, 0.01, 0.1, 0.3, 0.6, 1.0] {
            let m = Conductor::new(Microfacet::new(kind, alpha), Rgb::ZERO, Rgb::ONE);
            let mut min: f32 = 1.0;
            for i in 0..=100 {
                let a = m
                    .albedo(Vec3::new(0.0, 0.0, i as f32 / 100.0))
                    .max_element();
                assert!((0.0..=1.0 + 1e-4).contains(&a), "{kind:?} α={alpha}: {a}");
                min = min.min(a);
            }
            let a_normal = m.albedo(Vec3::Z).x;
            println!("{kind:?} α={alpha}: furnace albedo at normal {a_normal:.5}, min {min:.4}");
            // Narrow lobes lose almost nothing at normal incidence.
            if alpha <= 0.01 {
                assert!(a_normal > 0.999, "{kind:?} α={alpha}: {a_normal}");
            }
        }
    }
}

/// No NaN/Inf from any entry point, including α = 0.005, grazing and
/// exactly normal wo, and extreme sample values.
#[test]
fn no_nan_or_inf() {
    let us = [0.0f32, 1e-7, 0.5, 0.999_999_9, 1.0 - f32::EPSILON];
    for kind in [Ggx, Beckmann] {
        for alpha in [0.0f32, 0.005, 0.01, 1.0] {
            let m = gold(kind, alpha);
            for wo in [
                Vec3::Z,
                -Vec3::Z,
                Vec3::new(1.0, 0.0, 1e-7).normalize(),
                Vec3::X,
                wo_at(89.99),
                wo_at(-30.0),
            ] {
                let al = m.albedo(wo);
                assert!(al.is_finite() && al.min_element() >= 0.0);
                for &ux in &us {
                    for &uy in &us {
                        if let Some(s) = m.sample(wo, 0.5, Vec2::new(ux, uy), Mode::Radiance) {
                            assert!(
                                s.wi.is_finite()
                                    && s.f.is_finite()
                                    && s.pdf.is_finite()
                                    && s.pdf > 0.0
                            );
                        }
                        let h = m.distribution.sample_h(wo, Vec2::new(ux, uy));
                        assert!(h.is_finite() && h.z > 0.0);
                        let wi = spherical_direction(ux, 6.0 * uy);
                        let (f, p) = (m.eval(wo, wi, Mode::Radiance), m.pdf(wo, wi));
                        assert!(
                            f.is_finite() && f.min_element() >= 0.0 && p.is_finite() && p >= 0.0
                        );
                    }
                }
            }
        }
    }
}

/// The grid sampler used by the albedo table reproduces `sample_h`.
#[test]
fn sample_h_grid_matches_sample_h() {
    let ux = [0.01f32, 0.3, 0.77, 0.999];
    let uy = [0.0f32, 0.5, 0.9];
    let mut out = Vec::new();
    for kind in [Ggx, Beckmann] {
        let md = Microfacet::new(kind, 0.2);
        for deg in [0.0f32, 35.0, 80.0] {
            let wo = wo_at(deg);
            md.sample_h_grid(wo, &ux, &uy, &mut out);
            for (i, &x) in ux.iter().enumerate() {
                for (j, &y) in uy.iter().enumerate() {
                    let h = md.sample_h(wo, Vec2::new(x, y));
                    assert!(
                        (out[i * uy.len() + j] - h).length() < 1e-6,
                        "{kind:?} {deg}"
                    );
                }
            }
        }
    }
}
