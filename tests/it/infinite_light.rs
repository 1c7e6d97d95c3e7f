//! The constant environment light (`infinite`; src/light/infinite.rs):
//! - χ² of its direction sampling (`Lights::sample_point`, the direction
//!   is the point's normal) against `Lights::pdf_point` / P_select, 200 000
//!   samples on a 40 × 80 grid, seed 31, α = 0.01; negative control: the
//!   same samples against a density tilted by 10 % (∝ 1 + 0.1 cos θ) are
//!   rejected;
//! - the `env-furnace` (src/scene/env_furnace.rs): a diffuse quad of
//!   albedo ρ = ½ filling exactly half the film under L = 1, so that
//!   every pixel is exactly L (paths of 2 vertices) or ρL (3 vertices)
//!   and no path is longer. Every strategy C_{i,j} alone, unweighted,
//!   against the image mean of its length (L/2, ρL/2, 0), balance per
//!   length and its image; then per pixel, over the runs, the images of
//!   balance, power, pt, nee, lt-nee against L or ρL, and the image means
//!   of uniform, lt and max (16 runs of 64 spp: their pixels lean on the
//!   rare light walks straight into the lens). One-sample t-tests over
//!   R = 8 seeded renders (seeds 7000 + run, 8000 + …, 9000 + …),
//!   family-wise α = 0.01 Šidák-corrected over all of them; negative
//!   control: the environment's direction density off by 25 % in x_0's
//!   throughput (`Defect::EnvDirectionPdf`) fails the light-side
//!   strategies;
//! - the loader: `LightSource "infinite"` with `rgb L`, `scale`,
//!   `illuminance`, the default L, several lights summed; `filename`
//!   refused naming file and line.
//!
//! The MIS weights with an environment light are tested in mis_weights.rs.

use crate::common;

use common::pyramid::{pyramid_failures, pyramid_runs};
use common::{gof_accept, gof_reject, sidak, t_test};
use mislab::math::{Rgb, Vec3};
use mislab::scene::builtin::{env_furnace_closed_form, env_furnace_with};
use mislab::scene::Scene;
use mislab::stats::chi2::direction_gof;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::Strategy;
use mislab::transport::{render, Estimator, RenderSettings};

const ALPHA: f64 = 0.01;
const NMAX: u32 = 4;
const RUNS: u64 = 8;
const SPP: u32 = 16;
const SIZE: u32 = 8;
/// Estimators tested per pixel.
const ESTIMATORS: &[&str] = &["balance", "power", "pt", "nee", "lt-nee"];
/// Estimators tested on their image mean only: their per-pixel estimates
/// lean on C[1,-1], a light walk straight into the lens (about 0.1 % of
/// the light walks land on the film here), so that a pixel's mean over 8
/// runs is too skewed for a t-test; over the image it is not.
const IMAGE_ONLY: &[&str] = &["uniform", "lt", "max"];
/// Samples per pixel and runs of the image-only tests.
const IMAGE_SPP: u32 = 64;
const IMAGE_RUNS: u64 = 16;

fn scene() -> Scene {
    env_furnace_with(0.5, Rgb::splat(1.0), SIZE, 0.2).unwrap()
}

/// Tests of the furnace family: the pyramid (strategies, lengths, image)
/// and every estimator's pixels.
fn level() -> f64 {
    let pyramid = pyramid_strategies(NMAX).len() + (NMAX as usize - 1) + 1;
    sidak(
        ALPHA,
        pyramid + ESTIMATORS.len() * (SIZE * SIZE) as usize + IMAGE_ONLY.len(),
    )
}

fn strategy_failures(s: &Scene, defect: Defect, print: bool) -> Vec<String> {
    let f = env_furnace_closed_form(s);
    let r = pyramid_runs(s, "balance", defect, NMAX, RUNS, SPP, 7000);
    let per_length = |n: u32| f.per_length(n);
    let expected = |st: Strategy| f.per_length(st.n() as u32);
    pyramid_failures(&r, "balance", &expected, &per_length, level(), 0.0, print)
}

#[test]
fn every_strategy_matches_the_closed_form() {
    let s = scene();
    let env = s.lights.env.as_ref().unwrap();
    // the sphere holds the quad and the lens
    assert!(env.radius > 1.0 && env.radius < 2.0, "{env:?}");
    let fails = strategy_failures(&s, Defect::None, true);
    assert!(
        fails.is_empty(),
        "level {:.2e}:\n{}",
        level(),
        fails.join("\n")
    );
}

#[test]
fn every_pixel_is_l_or_rho_l_for_every_estimator() {
    let s = scene();
    let f = env_furnace_closed_form(&s);
    let mut fails = Vec::new();
    for (k, est) in ESTIMATORS.iter().enumerate() {
        let e = Estimator::parse(est).unwrap();
        let mut px: Vec<Vec<f64>> = vec![Vec::new(); (SIZE * SIZE) as usize];
        for run in 0..RUNS {
            let st = RenderSettings::new(SPP, NMAX, 8000 + 100 * k as u64 + run);
            let out = render(&s, &e, &st, &|_| {});
            assert_eq!(out.nonfinite, 0, "{est}");
            assert!(out.notes.is_empty(), "{est}: {:?}", out.notes);
            for (p, v) in px.iter_mut().enumerate() {
                let (x, y) = (p as u32 % SIZE, p as u32 / SIZE);
                let c = out.image.get(x, y);
                v.push((c[0] + c[1] + c[2]) as f64 / 3.0);
            }
        }
        let mut worst = 1.0f64;
        for (p, v) in px.iter().enumerate() {
            let (x, y) = (p as u32 % SIZE, p as u32 / SIZE);
            let on = f.on_object(&s, x, y);
            let want = f.pixel(on, 2) + f.pixel(on, 3);
            let (t, pv) = t_test(v, want);
            worst = worst.min(pv);
            if pv < level() {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                fails.push(format!(
                    "{est} pixel ({x}, {y}): mean {m} expected {want} (t = {t:.2}, p = {pv:.2e})"
                ));
            }
        }
        println!("{est}: smallest pixel p-value {worst:.3e}");
    }
    let total = f.per_length(2) + f.per_length(3);
    for (k, est) in IMAGE_ONLY.iter().enumerate() {
        let e = Estimator::parse(est).unwrap();
        let means: Vec<f64> = (0..IMAGE_RUNS)
            .map(|run| {
                let st = RenderSettings::new(IMAGE_SPP, NMAX, 9000 + 100 * k as u64 + run);
                let out = render(&s, &e, &st, &|_| {});
                assert_eq!(out.nonfinite, 0, "{est}");
                common::image_mean(&out.image)
            })
            .collect();
        let (t, pv) = t_test(&means, total);
        let m = means.iter().sum::<f64>() / means.len() as f64;
        println!("{est} image: mean {m:.5} expected {total} t {t:+.2} p {pv:.3}");
        if pv < level() {
            fails.push(format!(
                "{est} image: mean {m} expected {total} (t = {t:.2}, p = {pv:.2e})"
            ));
        }
    }
    assert!(
        fails.is_empty(),
        "level {:.2e}:\n{}",
        level(),
        fails.join("\n")
    );
}

#[test]
fn negative_control_wrong_environment_density_is_detected() {
    let fails = strategy_failures(&scene(), Defect::EnvDirectionPdf(1.25), false);
    assert!(
        fails.iter().any(|f| f.starts_with("C[0,1] unweighted"))
            && fails.iter().any(|f| f.starts_with("balance image"))
            && !fails.iter().any(|f| f.starts_with("C[-1,")),
        "a wrong environment density went unnoticed (or hit C[-1,j]): {fails:?}"
    );
}

#[test]
fn environment_directions_follow_their_density() {
    let s = scene();
    let light = s.lights.env_index().unwrap();
    assert!(s.lights.is_infinite(light) && !s.lights.is_delta(light));
    let pmf = s.lights.pdf_point(light) as f64 * 4.0 * std::f64::consts::PI;
    assert!((pmf - 1.0).abs() < 1e-6, "the only light: {pmf}");
    let gof = |claim: &dyn Fn(Vec3) -> f64| {
        direction_gof(
            200_000,
            40,
            80,
            31,
            |r| {
                let ls = s.lights.sample_point(&s.shapes, r.next_f32(), r.next_2d());
                assert!((ls.pdf_area as f64 - s.lights.pdf_point(light) as f64).abs() < 1e-9);
                Some(ls.point.ng)
            },
            claim,
        )
    };
    // the only light: P_select = 1, the density is p(y) itself
    let pdf = |_: Vec3| s.lights.pdf_point(light) as f64;
    gof_accept("environment direction", &gof(&pdf), ALPHA);
    let tilted = |w: Vec3| (1.0 + 0.1 * w.z as f64) / (4.0 * std::f64::consts::PI);
    gof_reject("density tilted by 10 %", &gof(&tilted), ALPHA);
}

/// Loads pbrt-v4 text as `scene.pbrt` in a fresh directory.
fn load_text(test: &str, text: &str) -> anyhow::Result<Scene> {
    let d = std::env::temp_dir().join(format!("mislab-infinite-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("scene.pbrt");
    std::fs::write(&p, text).unwrap();
    let s = mislab::scene::pbrt::load(&p);
    let _ = std::fs::remove_dir_all(&d);
    s
}

const HEADER: &str = "Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n";
const SPHERE: &str = "Material \"diffuse\"\nShape \"sphere\" \"float radius\" 1\n";

#[test]
fn loader_reads_constant_infinite_lights_and_refuses_maps() {
    let env = |text: &str| {
        let s = load_text("env", &format!("{HEADER}{text}{SPHERE}")).unwrap();
        s.lights.env.clone().expect("an environment light")
    };
    // rgb L and scale; the only light, with no area light needed
    let e =
        env("Rotate 30 1 0 0\nLightSource \"infinite\" \"rgb L\" [ 0.5 1 2 ] \"float scale\" 2\n");
    assert_eq!(e.radiance, Vec3::new(1.0, 2.0, 4.0));
    // default L (pbrt-v4's illuminant: 1 1 1) and illuminance E_v: L·E_v/π
    let e = env("LightSource \"infinite\" \"float illuminance\" 6.2831853\n");
    assert!(
        (e.radiance - Vec3::splat(2.0)).abs().max_element() < 1e-6,
        "{e:?}"
    );
    let e = env("LightSource \"infinite\"\n");
    assert_eq!(e.radiance, Vec3::ONE);
    // two constant environments are one with the sum
    let e = env("LightSource \"infinite\" \"rgb L\" [ 1 0 0 ]\nLightSource \"infinite\" \"rgb L\" [ 0 0 3 ]\n");
    assert_eq!(e.radiance, Vec3::new(1.0, 0.0, 3.0));
    // an area light keeps index 0, the environment comes last
    let s = load_text(
        "env-area",
        &format!("{HEADER}LightSource \"infinite\" \"rgb L\" [ 1 1 1 ]\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 2 3 ]\nShape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n{SPHERE}"),
    )
    .unwrap();
    assert_eq!((s.lights.count(), s.lights.env_index()), (2, Some(1)));
    assert!(s.lights.is_infinite(1) && !s.lights.is_infinite(0) && s.lights.hittable());
    // refused, naming file, line and column of the parameter
    for (text, at, why) in [
        (
            "LightSource \"infinite\"\n  \"string filename\" \"sky.exr\"\n",
            "scene.pbrt:5:3",
            "filename",
        ),
        (
            "LightSource \"infinite\" \"point3 portal\" [ 0 0 0  1 0 0  1 1 0  0 1 0 ]\n",
            "scene.pbrt:4:",
            "portal",
        ),
        (
            "LightSource \"infinite\" \"blackbody L\" 5000\n",
            "scene.pbrt:4:",
            "only RGB",
        ),
        (
            "LightSource \"infinite\" \"rgb L\" [ -1 1 1 ]\n",
            "scene.pbrt:4:1",
            "non-negative",
        ),
    ] {
        let e = match load_text("env-refused", &format!("{HEADER}{text}{SPHERE}")) {
            Ok(_) => panic!("{text}: expected an error"),
            Err(e) => format!("{e:#}"),
        };
        assert!(e.contains(at) && e.contains(why), "{text}: {e}");
    }
}

/// The bounding sphere holds the lens (a light walk must be able to reach
/// every lens point with density |cos θ|/(πr²)), also after the aperture
/// is widened: `Scene::refit_environment`, which the `--aperture`
/// override calls, grows it; the environment's power grows with r².
#[test]
fn bounding_sphere_holds_the_lens_after_refit() {
    let mut s = scene();
    let inside = |s: &Scene| {
        let e = s.lights.env.as_ref().unwrap();
        let c = &s.camera;
        [c.right, -c.right, c.up, -c.up]
            .iter()
            .all(|&a| (c.position + a * c.lens_radius - e.center).length() <= e.radius)
    };
    assert!(inside(&s));
    let (r0, p0) = (
        s.lights.env.as_ref().unwrap().radius,
        s.lights.total_power(),
    );
    s.camera.lens_radius = 3.0;
    assert!(!inside(&s), "the test needs a lens outside the old sphere");
    s.refit_environment().unwrap();
    assert!(inside(&s));
    let r1 = s.lights.env.as_ref().unwrap().radius;
    let ratio = (s.lights.total_power() / p0) as f64;
    assert!(r1 > r0 && (ratio - (r1 as f64 / r0 as f64).powi(2)).abs() < 1e-4);
}
