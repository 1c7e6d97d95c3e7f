//! Delta-position lights (`point`, `spot`; src/light/point.rs):
//! - the delta-light furnace (`scene::builtin::point_furnace_with`): a
//!   closed diffuse sphere (R = 1, albedo a = ½), the light at its centre,
//!   the camera inside with a thin lens. Every strategy C_{i,j} alone,
//!   unweighted, against the closed form of its path length
//!   (`DeltaFurnace::per_length`: a·I/(πR²) for n = 3, a^(n−2)·Φ/(4π²R²)
//!   after; for a point light a^(n−2)·I/(πR²), all lengths
//!   a·I/(πR²(1 − a))), C_{−1,j} against exactly 0 (it cannot produce a
//!   path that starts on a delta light), balance per length and its image
//!   against the truncated series. A point light, and a spot (cone 100°,
//!   delta 40°: the pixels see its full-intensity part, and its power, in
//!   the n ≥ 4 terms, goes through the smoothstep falloff's integral).
//!   The same spot beside an emitting sphere (Le·a^(n−2) more per length,
//!   which C_{−1,j} alone produces). One-sample t-tests over R = 8 seeded
//!   renders (seeds 4000, 5000, 6000 + run), family-wise α = 0.01
//!   Šidák-corrected over the tests of the three scenes; a mean within 1e-6 relative of the closed form passes
//!   (f32 rounding of the zero-variance NEE from the centre).
//! - negative control: the spot/point emission density off by 25 % in the
//!   light walk's throughput (`Defect::DeltaLightDirectionPdf`) fails the
//!   light-walk strategies;
//! - χ² of the spot's and the point light's emission directions against
//!   `Lights::pdf_direction` (α = 0.01 Šidák over 3 tests, seeds 21–23),
//!   negative control: a cone claimed 3° wider than sampled is rejected;
//! - no walk is traced for `pt`, whose image is black, with a note saying
//!   why.

use crate::common;

use common::pyramid::{pyramid_failures, pyramid_runs, PyramidRuns};
use common::{gof_accept, gof_reject, image_mean, sidak};
use mislab::light::Spot;
use mislab::math::{Vec3, PI};
use mislab::scene::builtin::{point_furnace_closed_form, point_furnace_with, DeltaFurnace};
use mislab::scene::Scene;
use mislab::stats::chi2::direction_gof;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::Strategy;
use mislab::transport::{render, Estimator, RenderSettings};

const ALBEDO: f32 = 0.5;
const I: f32 = PI;
const NMAX: u32 = 5;
const RUNS: u64 = 8;
const SPP: u32 = 12;
const ALPHA: f64 = 0.01;
/// Relative allowance for f32 rounding: C_{0,1} (NEE) and C_{1,1} from a
/// point light at the centre are exact up to it, so their spread is
/// rounding noise of ~1e-8 and a t-test alone would reject rounding.
const ROUNDING: f64 = 1e-6;
/// The spot's cone and delta angle (degrees).
const SPOT: (f32, f32) = (100.0, 40.0);

fn scene(spot: Option<(f32, f32)>) -> Scene {
    scene_le(spot, 0.0)
}

fn scene_le(spot: Option<(f32, f32)>, le: f32) -> Scene {
    let mut s = point_furnace_with(ALBEDO, I, spot, le, 0.2).unwrap();
    s.camera = s.camera.with_resolution(12, 12);
    s
}

/// Tests of one furnace render set: every strategy, every length, the image.
fn tests_per_scene() -> usize {
    pyramid_strategies(NMAX).len() + (NMAX as usize - 1) + 1
}

fn level() -> f64 {
    sidak(ALPHA, 3 * tests_per_scene())
}

fn failures(r: &PyramidRuns, f: &DeltaFurnace, print: bool) -> Vec<String> {
    let per_length = |n: u32| f.per_length(n);
    // C_{−1,j} cannot produce a path from a delta light
    let expected = |st: Strategy| {
        if st.i() == -1 {
            0.0
        } else {
            f.per_length(st.n() as u32)
        }
    };
    pyramid_failures(
        r,
        "balance",
        &expected,
        &per_length,
        level(),
        ROUNDING,
        print,
    )
}

#[test]
fn closed_form_sums_to_the_interreflection_series() {
    let s = scene(None);
    let f = point_furnace_closed_form(&s);
    let a = ALBEDO as f64;
    let want = a * I as f64 / (std::f64::consts::PI * (1.0 - a));
    let sum: f64 = (2..200).map(|n| f.per_length(n)).sum();
    // (Φ = 4π·I is computed in f32)
    assert!(
        (f.total() - want).abs() < 1e-6 && (sum - want).abs() < 1e-6,
        "{} {sum} {want}",
        f.total()
    );
    assert!((want - 1.0).abs() < 1e-6, "I = π, a = ½: radiance 1");
    // the spot: Φ through the smoothstep integral
    let f = point_furnace_closed_form(&scene(Some(SPOT)));
    let sp = Spot::new(-Vec3::Z, SPOT.0, SPOT.1);
    let phi = I as f64
        * 2.0
        * std::f64::consts::PI
        * ((1.0 - sp.cos_falloff_start as f64)
            + (sp.cos_falloff_start - sp.cos_falloff_end) as f64 / 2.0);
    assert!((f.power - phi).abs() < 1e-5 * phi, "{} vs {phi}", f.power);
}

#[test]
fn point_light_every_strategy_matches_the_closed_form() {
    let s = scene(None);
    let r = pyramid_runs(&s, "balance", Defect::None, NMAX, RUNS, SPP, 4000);
    let fails = failures(&r, &point_furnace_closed_form(&s), true);
    assert!(
        fails.is_empty(),
        "level {:.2e}:\n{}",
        level(),
        fails.join("\n")
    );
    // the strategies that must hit the light produced nothing at all
    for (k, st) in r.strategies.iter().enumerate() {
        if st.i() == -1 {
            assert!(r.unweighted[k].iter().all(|&m| m == 0.0), "{st}");
        }
    }
}

#[test]
fn spot_light_every_strategy_matches_the_closed_form() {
    let s = scene(Some(SPOT));
    let r = pyramid_runs(&s, "balance", Defect::None, NMAX, RUNS, SPP, 5000);
    let fails = failures(&r, &point_furnace_closed_form(&s), true);
    assert!(
        fails.is_empty(),
        "level {:.2e}:\n{}",
        level(),
        fails.join("\n")
    );
}

/// Both kinds of light: the sphere also emits Le = ½ (area furnace) beside
/// the spot. Light is picked by power among both; C_{−1,j} now produces
/// the paths from the area emission only (Le·a^(n−2)), the others both.
#[test]
fn area_and_spot_light_together_match_the_closed_form() {
    const LE: f64 = 0.5;
    let s = scene_le(Some(SPOT), LE as f32);
    assert_eq!((s.lights.lights.len(), s.lights.points.len()), (1, 1));
    let f = point_furnace_closed_form(&s);
    let a = ALBEDO as f64;
    let area = |n: u32| LE * a.powi(n as i32 - 2);
    let per_length = |n: u32| area(n) + f.per_length(n);
    let expected = |st: Strategy| {
        if st.i() == -1 {
            area(st.n() as u32)
        } else {
            per_length(st.n() as u32)
        }
    };
    let r = pyramid_runs(&s, "balance", Defect::None, NMAX, RUNS, SPP, 6000);
    let fails = pyramid_failures(
        &r,
        "balance",
        &expected,
        &per_length,
        level(),
        ROUNDING,
        true,
    );
    assert!(
        fails.is_empty(),
        "level {:.2e}:\n{}",
        level(),
        fails.join("\n")
    );
}

#[test]
fn negative_control_wrong_emission_density_is_detected() {
    let s = scene(Some(SPOT));
    let r = pyramid_runs(
        &s,
        "balance",
        Defect::DeltaLightDirectionPdf(1.25),
        NMAX,
        RUNS,
        SPP,
        5000,
    );
    let fails = failures(&r, &point_furnace_closed_form(&s), false);
    assert!(
        fails.iter().any(|f| f.starts_with("C[1,1] unweighted"))
            && fails.iter().any(|f| f.starts_with("balance image")),
        "a wrong spot emission density went unnoticed: {fails:?}"
    );
}

/// `pt` (C_{−1,j} only) traces nothing and renders black in a scene lit
/// only by a delta light, and says so; `nee` sees the light.
#[test]
fn path_tracing_is_black_and_says_why() {
    let s = scene(None);
    let st = RenderSettings::new(2, NMAX, 1);
    let out = render(&s, &Estimator::parse("pt").unwrap(), &st, &|_| {});
    assert_eq!((image_mean(&out.image), out.rays), (0.0, 0));
    assert!(
        out.notes
            .iter()
            .any(|n| n.contains("point/spot lights") && n.contains("C[-1,j] cannot produce")),
        "{:?}",
        out.notes
    );
    // nee takes C[-1,1] for n = 2: it misses a point light seen directly
    let out = render(&s, &Estimator::parse("nee").unwrap(), &st, &|_| {});
    assert!(image_mean(&out.image) > 0.5, "{}", image_mean(&out.image));
    assert!(
        out.notes.len() == 1 && out.notes[0].contains("paths of 2 vertices are missed"),
        "{:?}",
        out.notes
    );
    let out = render(&s, &Estimator::parse("balance").unwrap(), &st, &|_| {});
    assert!(out.notes.is_empty(), "{:?}", out.notes);
}

fn emission_gof(
    s: &Scene,
    light: u32,
    seed: u64,
    claim: &dyn Fn(Vec3) -> f64,
) -> mislab::stats::chi2::GofResult {
    direction_gof(
        200_000,
        40,
        80,
        seed,
        |r| Some(s.lights.sample_direction(light, Vec3::ZERO, r.next_2d()).0),
        claim,
    )
}

#[test]
fn emission_directions_follow_their_density() {
    let level = sidak(ALPHA, 3);
    // a spot with an oblique axis, and a wide one
    for (k, (axis, cone, delta)) in [
        (Vec3::new(1.0, 2.0, -1.0), 45.0f32, 10.0f32),
        (Vec3::new(0.0, -0.3, 1.0), 120.0, 60.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut b = mislab::scene::SceneBuilder::new("spot");
        let m = b.material(
            "m",
            Box::new(mislab::material::Diffuse::new(Vec3::splat(0.5))),
        );
        b.sphere(Vec3::ZERO, 10.0, m, None);
        b.point_light(mislab::light::PointLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
            spot: Some(Spot::new(axis.normalize(), cone, delta)),
        });
        let cam =
            mislab::camera::Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 4, 4, 0.0, 1.0);
        let s = b
            .build(
                cam,
                mislab::scene::SceneDefaults {
                    max_vertices: 4,
                    spp: 1,
                },
            )
            .unwrap();
        let pdf = |w: Vec3| s.lights.pdf_direction(0, Vec3::ZERO, w) as f64;
        let r = emission_gof(&s, 0, 21 + k as u64, &pdf);
        gof_accept(&format!("spot cone {cone}"), &r, level);
        // the returned density is pdf_direction's
        let mut rng = mislab::rng::Sampler::new(&[7, k as u64]);
        for _ in 0..1000 {
            let (w, p) = s.lights.sample_direction(0, Vec3::ZERO, rng.next_2d());
            assert!((p - s.lights.pdf_direction(0, Vec3::ZERO, w)).abs() <= 1e-6 * p);
            assert!(s.lights.delta(0).unwrap().intensity_towards(w).x >= 0.0);
        }
        if k == 0 {
            // negative control: the density of a cone 3° wider
            let wide = Spot::new(axis.normalize(), cone + 3.0, delta);
            let claim = |w: Vec3| {
                if wide.frame.n.dot(w) >= wide.cos_falloff_end {
                    1.0 / (2.0 * std::f64::consts::PI * (1.0 - wide.cos_falloff_end as f64))
                } else {
                    0.0
                }
            };
            gof_reject(
                "spot claimed 3 degrees wider",
                &emission_gof(&s, 0, 24, &claim),
                level,
            );
        }
    }
    let s = scene(None);
    let pdf = |w: Vec3| s.lights.pdf_direction(0, Vec3::ZERO, w) as f64;
    gof_accept("point light", &emission_gof(&s, 0, 23, &pdf), level);
}
