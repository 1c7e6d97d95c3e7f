//! The materials added for pbrt-v4 scenes: diffuse
//! transmission and the rough (Trowbridge–Reitz) dielectric.
//!
//! - χ² goodness of fit of `sample` against `pdf` over the whole sphere
//!   (`stats::chi2::direction_gof`), with `wo` outside and inside.
//! - Consistency: E[f |cos θi| / pdf] over `sample` equals ∫ f |cos θi| dωi
//!   estimated with uniform sphere directions (independent of the
//!   sampler), per mode.
//! - White furnace: diffuse transmission with R + T = 1 integrates to 1;
//!   in the furnace scene (all surfaces emitting Le with albedo a) an
//!   emitting diffuse-transmission sphere of R + T = a keeps the image at
//!   Le·Σ a^(n−2), rendered by BDPT through every strategy.
//! - The rough dielectric conserves energy up to single-scattering loss:
//!   its importance-mode albedo is ≤ 1 and tends to 1 (the smooth
//!   dielectric's R + T) as α → 0.
//! - The rough dielectric in scenes: `nee`, `lt-nee` and `balance` agree
//!   (Welch t) on a glass sphere and on a single interface over a light;
//!   a BSDF that is not its own adjoint (radiance-mode values used for
//!   importance) is rejected.
//!
//! Significance: family-wise α = 0.01, Šidák over the `M_TESTS` χ² tests
//! that must pass; negative controls are rejected at the same per-test
//! level. Integral checks: z-tests at 4.5σ (two-sided p ≈ 7e-6 each), each
//! with a negative control (the target off by 3 %) that must fail. Fixed
//! seeds.

use crate::common;

use common::{image_mean, mean_se, sidak, t_test, welch, wo_at};
use mislab::camera::Camera;
use mislab::material::{Bsdf, Diffuse, DiffuseTransmission, Mode, RoughDielectric};
use mislab::math::{Rgb, Vec3};
use mislab::rng::Sampler;
use mislab::sampling::{uniform_sphere, uniform_sphere_pdf};
use mislab::scene::{Emission, SceneBuilder, SceneDefaults};
use mislab::stats::chi2::GofResult;
use mislab::transport::{render, Estimator, RenderSettings};

const ALPHA: f64 = 0.01;
/// χ² tests in this file that must pass.
const M_TESTS: usize = 10;
const N: usize = 400_000;

fn level() -> f64 {
    sidak(ALPHA, M_TESTS)
}

fn gof(m: &dyn Bsdf, wo: Vec3, seed: u64, pdf: &dyn Fn(Vec3) -> f64) -> GofResult {
    common::bsdf_gof(m, wo, N, seed, pdf)
}

fn check_gof(name: &str, m: &dyn Bsdf, wo: Vec3, seed: u64) {
    let r = gof(m, wo, seed, &|wi| m.pdf(wo, wi) as f64);
    common::gof_accept(&format!("{name} wo.z={:.3}", wo.z), &r, level());
}

#[test]
fn diffuse_transmission_gof() {
    let m = DiffuseTransmission::new(Rgb::new(0.5, 0.3, 0.2), Rgb::new(0.2, 0.4, 0.3));
    for (k, deg) in [10.0f32, -50.0].into_iter().enumerate() {
        check_gof("diffusetransmission", &m, wo_at(deg), 500 + k as u64);
    }
    // Negative control: the lobe probabilities swapped in the claimed pdf.
    let swapped = DiffuseTransmission::new(m.transmittance, m.reflectance);
    let wo = wo_at(30.0);
    let r = gof(&m, wo, 510, &|wi| swapped.pdf(wo, wi) as f64);
    common::gof_reject("diffusetransmission, R and T swapped", &r, level());
}

#[test]
fn rough_dielectric_gof() {
    // 8 tests: α = 0.1, 0.4 × wo outside near normal, outside oblique,
    // inside oblique (partly total internal reflection), inside near normal.
    let mut seed = 600;
    for alpha in [0.1f32, 0.4] {
        let m = RoughDielectric::new(alpha, 1.5);
        for deg in [15.0f32, 70.0, -50.0, -10.0] {
            check_gof(&format!("roughdielectric α={alpha}"), &m, wo_at(deg), seed);
            seed += 1;
        }
    }
    // Negative controls: the pdf of another η (the refraction lobe moves),
    // and of another α.
    let m = RoughDielectric::new(0.2, 1.5);
    let wo = wo_at(40.0);
    let other_eta = RoughDielectric::new(0.2, 1.6);
    let r = gof(&m, wo, 620, &|wi| other_eta.pdf(wo, wi) as f64);
    common::gof_reject("roughdielectric η 1.5 vs pdf of η 1.6", &r, level());
    let other_alpha = RoughDielectric::new(0.22, 1.5);
    let r = gof(&m, wo, 621, &|wi| other_alpha.pdf(wo, wi) as f64);
    common::gof_reject("roughdielectric α 0.2 vs pdf of α 0.22", &r, level());
}

/// ∫ f |cos θi| dωi of channel 0 by uniform sphere directions, jittered
/// on a `k × k` grid of the unit square (stratification keeps the error of
/// a peaked lobe small), mean and SE over 8 independent replicates.
fn albedo_uniform(m: &dyn Bsdf, wo: Vec3, mode: Mode, k: usize, seed: u64) -> (f64, f64) {
    let reps: Vec<f64> = (0..8)
        .map(|rep| {
            let mut s = Sampler::new(&[seed, rep]);
            let mut sum = 0.0f64;
            for i in 0..k {
                for j in 0..k {
                    let j2 = s.next_2d();
                    let u = mislab::math::Vec2::new(
                        (i as f32 + j2.x) / k as f32,
                        (j as f32 + j2.y) / k as f32,
                    );
                    let wi = uniform_sphere(u);
                    sum += (m.eval(wo, wi, mode).x * wi.z.abs() / uniform_sphere_pdf()) as f64;
                }
            }
            sum / (k * k) as f64
        })
        .collect();
    mean_se(&reps)
}

/// E[f |cos θi| / pdf] of channel 0 over `sample` (lost samples count 0).
fn albedo_sampled(m: &dyn Bsdf, wo: Vec3, mode: Mode, n: usize, seed: u64) -> (f64, f64) {
    let mut s = Sampler::new(&[seed]);
    let v: Vec<f64> = (0..n)
        .map(|_| match m.sample(wo, s.next_f32(), s.next_2d(), mode) {
            Some(b) if b.pdf > 0.0 => (b.f.x * b.wi.z.abs() / b.pdf) as f64,
            _ => 0.0,
        })
        .collect();
    mean_se(&v)
}

/// |a − b| within 4.5 combined standard errors.
fn agree(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() <= 4.5 * (a.1 * a.1 + b.1 * b.1).sqrt()
}

#[test]
fn diffuse_transmission_white_furnace() {
    // R + T = 1 per channel: the albedo is exactly 1 on both sides.
    let m = DiffuseTransmission::new(Rgb::splat(0.35), Rgb::splat(0.65));
    for (k, deg) in [5.0f32, 60.0, -40.0].into_iter().enumerate() {
        let wo = wo_at(deg);
        let u = albedo_uniform(&m, wo, Mode::Radiance, 64, 700 + k as u64);
        println!(
            "diffusetransmission wo.z={:.3}: albedo {:.5} ± {:.5}",
            wo.z, u.0, u.1
        );
        assert!(agree(u, (1.0, 0.0)), "{u:?}");
        assert!(!agree(u, (0.97, 0.0)), "negative control: 0.97 accepted");
        let s = albedo_sampled(&m, wo, Mode::Radiance, 100_000, 710 + k as u64);
        assert!((s.0 - 1.0).abs() < 1e-5, "sampled weights {s:?}");
    }
}

#[test]
fn rough_dielectric_energy_and_consistency() {
    for (k, (alpha, deg)) in [(0.2f32, 20.0f32), (0.4, 60.0), (0.3, -30.0), (0.25, -60.0)]
        .into_iter()
        .enumerate()
    {
        let m = RoughDielectric::new(alpha, 1.5);
        let wo = wo_at(deg);
        for mode in [Mode::Importance, Mode::Radiance] {
            let seed = 800 + 10 * k as u64 + (mode == Mode::Radiance) as u64;
            let u = albedo_uniform(&m, wo, mode, 384, seed);
            let s = albedo_sampled(&m, wo, mode, 100_000, seed + 5);
            println!(
                "roughdielectric α={alpha} wo.z={:.3} {mode:?}: uniform {:.4} ± {:.4}, sampled {:.4} ± {:.4}",
                wo.z, u.0, u.1, s.0, s.1
            );
            assert!(agree(u, s), "sample() weights disagree with eval/pdf");
            // Negative control: sampled weights 3 % off are told apart.
            assert!(!agree(u, (s.0 * 0.97, s.1 * 0.97)), "3 % not detected");
            if mode == Mode::Importance {
                assert!(s.0 <= 1.0 + 4.5 * s.1, "gains energy: {s:?}");
            }
        }
    }
    // α → 0: the smooth dielectric's R + T = 1 (importance mode).
    let m = RoughDielectric::new(0.01, 1.5);
    let s = albedo_sampled(&m, wo_at(35.0), Mode::Importance, 200_000, 900);
    println!("roughdielectric α=0.01: albedo {:.5} ± {:.5}", s.0, s.1);
    assert!((s.0 - 1.0).abs() < 0.01, "{s:?}");
}

/// The furnace (an emitting sphere of radius 1, diffuse albedo a, two-sided
/// Le) with an emitting diffuse-transmission sphere of radius 0.4 in front
/// of the camera: R + T = a, so every surface still has albedo a and the
/// radiance of a path of n vertices is Le·a^(n−2). `t_scale` scales T (the
/// negative control).
fn transmission_furnace(a: f32, le: f32, t_scale: f32) -> mislab::scene::Scene {
    let mut b = SceneBuilder::new("transmission-furnace");
    let emit = Some(Emission {
        radiance: Rgb::splat(le),
        two_sided: true,
    });
    let wall = b.material("wall", Box::new(Diffuse::new(Rgb::splat(a))));
    b.sphere(Vec3::ZERO, 1.0, wall, emit);
    let (r, t) = (0.3 * a, 0.7 * a * t_scale);
    let sheet = b.material(
        "sheet",
        Box::new(DiffuseTransmission::new(Rgb::splat(r), Rgb::splat(t))),
    );
    b.sphere(Vec3::new(0.0, 0.0, -0.5), 0.4, sheet, emit);
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 0.2),
        -Vec3::Z,
        Vec3::Y,
        60.0,
        12,
        12,
        0.0,
        1.0,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 5,
            spp: 8,
        },
    )
    .unwrap()
}

#[test]
fn diffuse_transmission_furnace_scene() {
    const A: f32 = 0.5;
    const LE: f32 = 1.0;
    const NMAX: u32 = 5;
    let expected: f64 = (2..=NMAX).map(|n| (LE * A.powi(n as i32 - 2)) as f64).sum();
    let level = sidak(ALPHA, 2 * 2);
    let runs = |scene: &mislab::scene::Scene, est: &str| -> Vec<f64> {
        let est = Estimator::parse(est).unwrap();
        (0..10)
            .map(|run| {
                let out = render(
                    scene,
                    &est,
                    &RenderSettings::new(8, NMAX, 40 + run),
                    &|_| {},
                );
                assert_eq!(out.nonfinite, 0);
                image_mean(&out.image)
            })
            .collect()
    };
    let good = transmission_furnace(A, LE, 1.0);
    let bad = transmission_furnace(A, LE, 1.25);
    for est in ["balance", "pt"] {
        let (t, p) = t_test(&runs(&good, est), expected);
        println!("transmission furnace {est}: t {t:+.2} p {p:.3} (level {level:.2e})");
        assert!(p > level, "{est}: t {t}");
        // Negative control: T 25 % too large (the sphere's albedo 0.5875
        // instead of 0.5).
        let (t, p) = t_test(&runs(&bad, est), expected);
        println!("  T x1.25: t {t:+.2} p {p:.2e}");
        assert!(p <= level, "{est}: T x1.25 not detected");
    }
}

/// A sphere of material `m` on a diffuse floor under a one-sided quad
/// light, seen from above at an angle.
fn sphere_scene(m: Box<dyn Bsdf>) -> mislab::scene::Scene {
    let mut b = SceneBuilder::new("sphere-on-floor");
    let floor = b.material("floor", Box::new(Diffuse::new(Rgb::splat(0.6))));
    let glass = b.material("sphere", m);
    let black = b.material("light", Box::new(Diffuse::new(Rgb::ZERO)));
    let (s, y) = (3.0, 0.0);
    b.quad(
        Vec3::new(-s, y, -s),
        Vec3::new(s, y, -s),
        Vec3::new(s, y, s),
        Vec3::new(-s, y, s),
        floor,
        None,
    );
    b.sphere(Vec3::new(0.0, 1.0, 0.0), 1.0, glass, None);
    let l = 0.6;
    // Wound so that the normal faces down (−y), towards the scene.
    b.quad(
        Vec3::new(-l, 4.0, -l),
        Vec3::new(l, 4.0, -l),
        Vec3::new(l, 4.0, l),
        Vec3::new(-l, 4.0, l),
        black,
        Some(Emission {
            radiance: Rgb::splat(10.0),
            two_sided: false,
        }),
    );
    build_12x12(b, Vec3::new(0.0, 3.5, 4.0), Vec3::new(0.0, 0.8, 0.0), 40.0)
}

/// Builds the scene with a 12 × 12 pinhole camera at `eye` looking at
/// `target` (up +y, field of view `fov` degrees).
fn build_12x12(b: SceneBuilder, eye: Vec3, target: Vec3, fov: f32) -> mislab::scene::Scene {
    let camera = Camera::look_at(eye, target, Vec3::Y, fov, 12, 12, 0.0, 1.0);
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 6,
            spp: 8,
        },
    )
    .unwrap()
}

/// A deliberately wrong BSDF for the negative control: the rough
/// dielectric with the radiance-mode value (1/η′² on refraction) returned
/// in importance mode too, the classic non-adjoint transmission bug.
#[derive(Debug)]
struct RadianceOnly(RoughDielectric);

impl Bsdf for RadianceOnly {
    fn class_at(&self, wo: Vec3, wi: Vec3) -> mislab::material::VertexClass {
        self.0.class_at(wo, wi)
    }
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        self.0.eval(wo, wi, Mode::Radiance)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.0.pdf(wo, wi)
    }
    fn sample(
        &self,
        wo: Vec3,
        uc: f32,
        u: mislab::math::Vec2,
        _mode: Mode,
    ) -> Option<mislab::material::BsdfSample> {
        self.0.sample(wo, uc, u, Mode::Radiance)
    }
    fn albedo(&self, wo: Vec3) -> Rgb {
        self.0.albedo(wo)
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn name(&self) -> &'static str {
        "radiance-only"
    }
}

/// The rough dielectric through the transport: path tracing with
/// next-event estimation (`nee`: radiance-mode sampling and evaluation),
/// light tracing with connections to the camera (`lt-nee`: importance-mode
/// sampling and evaluation at every glass vertex) and BDPT (`balance`:
/// every pdf in the MIS weights) render the same image mean (Welch t per
/// pair, α = 0.01, Šidák over 3 pairs per scene), on a rough glass sphere
/// on a floor and on a single rough interface over a light
/// ([`sheet_scene`]). Negative control, on the sheet: `lt-nee` with
/// the radiance-mode BSDF used for importance too ([`RadianceOnly`]) is
/// rejected against `nee`.
/// A rough-glass sheet (one interface, normal up: glass below) over a
/// one-sided quad light facing up and a diffuse floor, seen from above:
/// paths cross the interface once, so the radiance/importance asymmetry
/// of refraction (1/η′²) does not cancel as it does through a closed
/// object.
fn sheet_scene(m: Box<dyn Bsdf>) -> mislab::scene::Scene {
    let mut b = SceneBuilder::new("glass-sheet");
    let floor = b.material("floor", Box::new(Diffuse::new(Rgb::splat(0.6))));
    let glass = b.material("sheet", m);
    let black = b.material("light", Box::new(Diffuse::new(Rgb::ZERO)));
    let quad = |b: &mut SceneBuilder, y: f32, s: f32, m: u32, e: Option<Emission>| {
        // Wound so that the normal faces up (+y).
        b.quad(
            Vec3::new(-s, y, -s),
            Vec3::new(-s, y, s),
            Vec3::new(s, y, s),
            Vec3::new(s, y, -s),
            m,
            e,
        )
    };
    quad(&mut b, -0.5, 3.0, floor, None);
    let light = Some(Emission {
        radiance: Rgb::splat(5.0),
        two_sided: false,
    });
    quad(&mut b, 0.0, 0.5, black, light);
    quad(&mut b, 0.7, 1.5, glass, None);
    build_12x12(b, Vec3::new(0.0, 3.0, 2.0), Vec3::ZERO, 50.0)
}

#[test]
fn rough_dielectric_strategies_agree() {
    let level = sidak(ALPHA, 6);
    let runs = |scene: &mislab::scene::Scene, est: &str, seed0: u64| -> Vec<f64> {
        let e = Estimator::parse(est).unwrap();
        (0..8)
            .map(|run| {
                let out = render(scene, &e, &RenderSettings::new(16, 6, seed0 + run), &|_| {});
                assert_eq!(out.nonfinite, 0, "{est}");
                image_mean(&out.image)
            })
            .collect()
    };
    let glass = || Box::new(RoughDielectric::new(0.3, 1.5));
    let mut nee = Vec::new();
    for (name, scene) in [
        ("sphere", sphere_scene(glass())),
        ("sheet", sheet_scene(glass())),
    ] {
        nee = runs(&scene, "nee", 100);
        let lt = runs(&scene, "lt-nee", 200);
        let bal = runs(&scene, "balance", 300);
        for (tag, a, b) in [
            ("nee/lt-nee", &nee, &lt),
            ("nee/balance", &nee, &bal),
            ("lt-nee/balance", &lt, &bal),
        ] {
            let (t, p) = welch(a, b);
            println!("rough glass {name} {tag}: t {t:+.2} p {p:.3} (level {level:.2e}); means {:.4} {:.4}", mean_se(a).0, mean_se(b).0);
            assert!(p > level, "{name}: {tag} disagree");
        }
    }
    let wrong = sheet_scene(Box::new(RadianceOnly(RoughDielectric::new(0.3, 1.5))));
    let (t, p) = welch(&nee, &runs(&wrong, "lt-nee", 200));
    println!("negative control nee vs lt-nee with radiance-mode BSDF: t {t:+.2} p {p:.2e}");
    assert!(p <= level, "the non-adjoint BSDF was not detected");
}
