//! The random scenes of the MIS bookkeeping tests: a closed (or, under an
//! environment light, open) box with random materials, spheres, a quad
//! light and a sphere light, optionally point and spot lights, seen by a
//! pinhole or thin-lens camera.

use mislab::camera::Camera;
use mislab::light::{PointLight, Spot};
use mislab::material::{
    Conductor, Dielectric, Diffuse, DiffuseTransmission, Microfacet, MicrofacetKind, Mirror, Phong,
    RoughDielectric, Sum,
};
use mislab::math::{Rgb, Vec3};
use mislab::rng::Sampler;
use mislab::scene::{Emission, Scene, SceneBuilder, SceneDefaults};

/// A closed box with random materials, a random sphere or two, a quad
/// light and a sphere light; with `delta_lights` also a point light and
/// a spot light.
pub(super) fn random_scene(seed: u64, lens_radius: f32, delta_lights: bool) -> Scene {
    random_scene_with(seed, lens_radius, delta_lights, false)
}

/// [`random_scene`]; with `env` the box is open (no +x wall, no ceiling)
/// under a constant environment light.
pub(super) fn random_scene_with(
    seed: u64,
    lens_radius: f32,
    delta_lights: bool,
    env: bool,
) -> Scene {
    let mut rng = Sampler::new(&[seed, 42]);
    let mut b = SceneBuilder::new("random");
    let mats = vec![
        b.material("diffuse", Box::new(Diffuse::new(Rgb::new(0.7, 0.5, 0.3)))),
        b.material("phong", Box::new(Phong::new(Rgb::splat(0.6), 20.0))),
        b.material("mirror", Box::new(Mirror::new(Rgb::splat(0.9)))),
        b.material("glass", Box::new(Dielectric::new(1.5))),
        b.material(
            "conductor",
            Box::new(Conductor::new(
                Microfacet::new(MicrofacetKind::Ggx, 0.3),
                Rgb::new(0.2, 0.9, 1.1),
                Rgb::new(3.9, 2.4, 2.1),
            )),
        ),
        b.material("rough glass", Box::new(RoughDielectric::new(0.3, 1.5))),
        b.material(
            "diffuse transmission",
            Box::new(DiffuseTransmission::new(Rgb::splat(0.4), Rgb::splat(0.4))),
        ),
        b.material(
            "beckmann",
            Box::new(Conductor::new(
                Microfacet::new(MicrofacetKind::Beckmann, 0.2),
                Rgb::new(0.2, 0.9, 1.1),
                Rgb::new(3.9, 2.4, 2.1),
            )),
        ),
        b.material(
            "sum",
            Box::new(Sum::new(vec![
                Box::new(Diffuse::new(Rgb::splat(0.2))),
                Box::new(Phong::new(Rgb::splat(0.5), 60.0)),
            ])),
        ),
    ];
    let pick = |rng: &mut Sampler| mats[(rng.next_f32() * mats.len() as f32) as usize % mats.len()];
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let walls = [
        [
            c(-1., -1., -1.),
            c(1., -1., -1.),
            c(1., 1., -1.),
            c(-1., 1., -1.),
        ],
        [
            c(-1., -1., 1.),
            c(-1., 1., 1.),
            c(1., 1., 1.),
            c(1., -1., 1.),
        ],
        [
            c(-1., -1., -1.),
            c(-1., 1., -1.),
            c(-1., 1., 1.),
            c(-1., -1., 1.),
        ],
        [
            c(1., -1., -1.),
            c(1., -1., 1.),
            c(1., 1., 1.),
            c(1., 1., -1.),
        ],
        [
            c(-1., -1., -1.),
            c(-1., -1., 1.),
            c(1., -1., 1.),
            c(1., -1., -1.),
        ],
        [
            c(-1., 1., -1.),
            c(1., 1., -1.),
            c(1., 1., 1.),
            c(-1., 1., 1.),
        ],
    ];
    for (k, w) in walls.iter().enumerate() {
        // keep two walls diffuse so that there is always something to connect to
        let m = if k < 2 { mats[0] } else { pick(&mut rng) };
        if env && (k == 3 || k == 5) {
            continue;
        }
        b.quad(w[0], w[1], w[2], w[3], m, None);
    }
    for _ in 0..2 {
        let center = c(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.8,
            rng.next_f32() - 0.5,
        );
        let m = pick(&mut rng);
        b.sphere(center, 0.2 + 0.2 * rng.next_f32(), m, None);
    }
    let light = Some(Emission {
        radiance: Rgb::splat(5.0),
        two_sided: false,
    });
    b.quad(
        c(-0.3, 0.99, -0.3),
        c(0.3, 0.99, -0.3),
        c(0.3, 0.99, 0.3),
        c(-0.3, 0.99, 0.3),
        mats[0],
        light,
    );
    b.sphere(
        c(0.6, 0.5, 0.2),
        0.1,
        mats[0],
        Some(Emission {
            radiance: Rgb::splat(3.0),
            two_sided: false,
        }),
    );
    if delta_lights {
        b.point_light(PointLight {
            position: c(-0.5, 0.6, -0.4),
            intensity: Rgb::new(2.0, 3.0, 1.0),
            spot: None,
        });
        b.point_light(PointLight {
            position: c(0.5, 0.8, 0.5),
            intensity: Rgb::splat(6.0),
            spot: Some(Spot::new(c(-0.3, -1.0, -0.4).normalize(), 50.0, 15.0)),
        });
    }
    if env {
        b.environment(Rgb::new(0.4, 0.6, 0.9));
    }
    let cam = Camera::look_at(
        c(0.0, -0.3, 0.95),
        c(0.3, 0.5, 0.0),
        Vec3::Y,
        75.0,
        12,
        12,
        lens_radius,
        1.5,
    );
    b.build(
        cam,
        SceneDefaults {
            max_vertices: 7,
            spp: 1,
        },
    )
    .unwrap()
}
