//! Chi-square goodness of fit of the light and lens samplers:
//! - emitter points drawn with p(y) = L(y)/L over two quad emitters of
//!   different power (and one two-sided), mapped to the unit square;
//! - emission directions (cosine-weighted, one- and two-sided) against
//!   `Lights::pdf_direction`;
//! - lens points uniform on the aperture (A_pe).
//!
//! Family-wise α = 0.01, Šidák over the tests of this file; fixed seeds.
//! Negative controls: light selection claimed uniform instead of
//! power-proportional, and a uniform-hemisphere density claimed for the
//! cosine-weighted emission, must be rejected.

use mislab::camera::Camera;
use mislab::material::Diffuse;
use mislab::math::{Rgb, Vec2, Vec3, PI};
use mislab::scene::{Emission, Scene, SceneBuilder, SceneDefaults};
use mislab::stats::chi2::{direction_gof, sidak, square_gof};

const TESTS: usize = 6;
const ALPHA: f64 = 0.01;

/// Two unit-square emitters side by side in the plane z = 0 (x ∈ [0,1]
/// and x ∈ [2,3]), radiance 1 and 3; the second optionally two-sided.
fn two_lights(two_sided: bool) -> Scene {
    let mut b = SceneBuilder::new("lights");
    let m = b.material("black", Box::new(Diffuse::new(Rgb::ZERO)));
    let q = |x0: f32| {
        [
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x0 + 1.0, 0.0, 0.0),
            Vec3::new(x0 + 1.0, 1.0, 0.0),
            Vec3::new(x0, 1.0, 0.0),
        ]
    };
    let [a, bb, c, d] = q(0.0);
    b.quad(
        a,
        bb,
        c,
        d,
        m,
        Some(Emission {
            radiance: Rgb::splat(1.0),
            two_sided: false,
        }),
    );
    let [a, bb, c, d] = q(2.0);
    b.quad(
        a,
        bb,
        c,
        d,
        m,
        Some(Emission {
            radiance: Rgb::new(2.0, 3.0, 4.0),
            two_sided,
        }),
    );
    let cam = Camera::look_at(
        Vec3::new(1.5, 0.5, 5.0),
        Vec3::new(1.5, 0.5, 0.0),
        Vec3::Y,
        40.0,
        8,
        8,
        0.0,
        1.0,
    );
    b.build(
        cam,
        SceneDefaults {
            max_vertices: 4,
            spp: 1,
        },
    )
    .unwrap()
}

/// Fraction of the power in the second quad (emitters 2 and 3: every
/// triangle is an emitter of its own).
fn second_fraction(two_sided: bool) -> f64 {
    let p2 = 3.0 * if two_sided { 2.0 } else { 1.0 };
    p2 / (1.0 + p2)
}

fn point_gof(two_sided: bool, claimed_second: f64) -> f64 {
    let scene = two_lights(two_sided);
    let r = square_gof(
        200_000,
        20,
        10,
        7,
        |s| {
            let ls = scene
                .lights
                .sample_point(&scene.shapes, s.next_f32(), s.next_2d());
            let p = ls.point.p;
            // x ∈ [0,1] ∪ [2,3] → u ∈ [0, 0.5) ∪ [0.5, 1)
            let u = if p.x < 1.5 {
                p.x * 0.5
            } else {
                0.5 + (p.x - 2.0) * 0.5
            };
            Some(Vec2::new(
                u.clamp(0.0, 0.999_999),
                p.y.clamp(0.0, 0.999_999),
            ))
        },
        |u| {
            if u.x < 0.5 {
                2.0 * (1.0 - claimed_second)
            } else {
                2.0 * claimed_second
            }
        },
    );
    println!(
        "emitter points (two-sided {two_sided}, claimed share {claimed_second:.3}): p = {:.4}",
        r.p_value
    );
    r.p_value
}

#[test]
fn emitter_points_follow_power() {
    let level = sidak(ALPHA, TESTS);
    assert!(point_gof(false, second_fraction(false)) >= level);
    assert!(point_gof(true, second_fraction(true)) >= level);
    // pdf_point agrees with the power share: density = share / area (area 1)
    let scene = two_lights(true);
    assert!((scene.lights.pdf_point(2) as f64 - second_fraction(true)).abs() < 1e-5);
}

#[test]
fn negative_control_uniform_light_selection_is_rejected() {
    assert!(point_gof(false, 0.5) < sidak(ALPHA, TESTS));
}

fn emission_gof(two_sided: bool, claim_uniform: bool) -> f64 {
    let scene = two_lights(two_sided);
    let n = Vec3::Z;
    let r = direction_gof(
        200_000,
        40,
        80,
        11,
        |s| Some(scene.lights.sample_direction(2, n, s.next_2d()).0),
        |w| {
            if claim_uniform {
                if w.z > 0.0 {
                    1.0 / (2.0 * PI as f64)
                } else {
                    0.0
                }
            } else {
                scene.lights.pdf_direction(2, n, w) as f64
            }
        },
    );
    println!(
        "emission directions (two-sided {two_sided}, uniform claim {claim_uniform}): p = {:.4}",
        r.p_value
    );
    r.p_value
}

#[test]
fn emission_directions_are_cosine_weighted() {
    let level = sidak(ALPHA, TESTS);
    assert!(emission_gof(false, false) >= level);
    assert!(emission_gof(true, false) >= level);
    // the returned density equals pdf_direction
    let scene = two_lights(true);
    let mut s = mislab::rng::Sampler::new(&[5]);
    for _ in 0..1000 {
        let (w, pdf) = scene.lights.sample_direction(2, Vec3::Z, s.next_2d());
        assert!((pdf - scene.lights.pdf_direction(2, Vec3::Z, w)).abs() <= 1e-5 * pdf.max(1e-3));
    }
}

#[test]
fn negative_control_uniform_emission_claim_is_rejected() {
    assert!(emission_gof(false, true) < sidak(ALPHA, TESTS));
}

#[test]
fn lens_points_are_uniform_on_the_aperture() {
    let cam = Camera::look_at(
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Y,
        40.0,
        8,
        8,
        0.5,
        2.0,
    );
    // (r²/R², φ/2π) is uniform on the square for a uniform disk sample
    let r = square_gof(
        100_000,
        16,
        16,
        13,
        |s| {
            let p = cam.sample_lens(s.next_2d()) - cam.position;
            let (x, y) = (p.dot(cam.right), p.dot(cam.up));
            let phi = y.atan2(x).rem_euclid(2.0 * PI);
            Some(Vec2::new(
                ((x * x + y * y) / 0.25).min(0.999_999),
                (phi / (2.0 * PI)).min(0.999_999),
            ))
        },
        |_| 1.0,
    );
    println!("lens points: p = {:.4}", r.p_value);
    assert!(r.p_value >= sidak(ALPHA, TESTS));
    assert!((cam.lens_pdf_area() - 1.0 / (PI * 0.25)).abs() < 1e-5);
}
