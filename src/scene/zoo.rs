//! The built-in `material-zoo`: one small closed box holding every
//! material of `material/` that the other built-in scenes lack, each
//! where it carries real weight in the image, so that the regression
//! suite (`experiments/regression/material-zoo.json`) exercises their
//! evaluation, sampling and densities in every strategy C[i,j]:
//!
//! - the floor: a `Sum` of a Lambertian lobe and a GGX conductor
//!   (α = 0.3, gold-like η, k), so lobe selection by albedo is used;
//! - the back wall: a diffuse reflectance from a 4 × 4 image texture;
//! - a Beckmann conductor sphere (α = 0.2, copper-like η, k), a GGX
//!   conductor sphere of low roughness (α = 0.05) and a rough dielectric
//!   sphere (GGX, α = 0.25, η = 1.5);
//! - a diffuse-transmission panel standing in the light's path.
//!
//! The box is [−1, 1]³ (z up), closed, every wall two-sided diffuse unless
//! stated; a 0.5 × 0.5 one-sided area light on the ceiling emits
//! downwards; the pinhole camera sits inside, near the front wall, looking
//! along +y and down (fov 70°, 64 × 64, 5 vertices). The numbers are chosen here,
//! not published: the scene is a test fixture, not a benchmark.

use std::sync::Arc;

use anyhow::Result;

use super::{Emission, SceneBuilder, SceneDefaults};
use crate::camera::Camera;
use crate::material::texture::ImageTexture;
use crate::material::{
    Bsdf, Conductor, Diffuse, DiffuseTransmission, Microfacet, MicrofacetKind, RoughDielectric, Sum,
};
use crate::math::{Rgb, Vec3};
use crate::scene::Scene;

/// Radiance of the ceiling light (grey).
pub const ZOO_LE: f32 = 12.0;

/// Builds the `material-zoo` scene.
pub fn material_zoo() -> Result<Scene> {
    let mut b = SceneBuilder::new("material-zoo");
    let gold = Conductor::new(
        Microfacet::new(MicrofacetKind::Ggx, 0.3),
        Rgb::new(0.18, 0.42, 1.37),
        Rgb::new(3.42, 2.35, 1.77),
    );
    let floor_lobes: Vec<Box<dyn Bsdf>> =
        vec![Box::new(Diffuse::new(Rgb::splat(0.3))), Box::new(gold)];
    let floor = b.material("floor", Box::new(Sum::new(floor_lobes)));
    let (lo, hi) = (Rgb::new(0.15, 0.2, 0.6), Rgb::new(0.75, 0.7, 0.6));
    let texels = (0..16)
        .map(|k| if (k / 4 + k % 4) % 2 == 0 { lo } else { hi })
        .collect();
    let checker = Arc::new(ImageTexture::new("zoo-checker", 4, 4, texels)?);
    let back = b.textured_material("back", checker);
    let white = b.material("white", Box::new(Diffuse::new(Rgb::splat(0.7))));
    let red = b.material("red", Box::new(Diffuse::new(Rgb::new(0.7, 0.15, 0.12))));
    let green = b.material("green", Box::new(Diffuse::new(Rgb::new(0.15, 0.6, 0.15))));

    let p = Vec3::new;
    // Walls: floor (z = −1), ceiling, back (y = 1), front (y = −1), left, right.
    let walls = [
        (
            [
                p(-1., -1., -1.),
                p(1., -1., -1.),
                p(1., 1., -1.),
                p(-1., 1., -1.),
            ],
            floor,
        ),
        (
            [
                p(-1., -1., 1.),
                p(-1., 1., 1.),
                p(1., 1., 1.),
                p(1., -1., 1.),
            ],
            white,
        ),
        (
            [
                p(-1., 1., -1.),
                p(1., 1., -1.),
                p(1., 1., 1.),
                p(-1., 1., 1.),
            ],
            back,
        ),
        (
            [
                p(-1., -1., -1.),
                p(-1., -1., 1.),
                p(1., -1., 1.),
                p(1., -1., -1.),
            ],
            white,
        ),
        (
            [
                p(-1., -1., -1.),
                p(-1., 1., -1.),
                p(-1., 1., 1.),
                p(-1., -1., 1.),
            ],
            red,
        ),
        (
            [
                p(1., -1., -1.),
                p(1., -1., 1.),
                p(1., 1., 1.),
                p(1., 1., -1.),
            ],
            green,
        ),
    ];
    for ([a, bb, c, d], m) in walls {
        b.quad(a, bb, c, d, m, None);
    }
    // The light, just below the ceiling; winding with normal −z.
    let (s, z) = (0.25, 0.999);
    let emission = Emission {
        radiance: Rgb::splat(ZOO_LE),
        two_sided: false,
    };
    b.quad(
        p(-s, -s, z),
        p(-s, s, z),
        p(s, s, z),
        p(s, -s, z),
        white,
        Some(emission),
    );

    let copper = Conductor::new(
        Microfacet::new(MicrofacetKind::Beckmann, 0.2),
        Rgb::new(0.27, 0.68, 1.32),
        Rgb::new(3.61, 2.62, 2.29),
    );
    let copper = b.material("beckmann-copper", Box::new(copper));
    let shiny = Conductor::new(
        Microfacet::new(MicrofacetKind::Ggx, 0.05),
        Rgb::new(1.5, 1.0, 0.6),
        Rgb::new(3.0, 3.0, 3.0),
    );
    let shiny = b.material("ggx-shiny", Box::new(shiny));
    let glass = b.material("rough-glass", Box::new(RoughDielectric::new(0.25, 1.5)));
    let panel = DiffuseTransmission::new(Rgb::splat(0.3), Rgb::new(0.5, 0.45, 0.35));
    let panel = b.material("panel", Box::new(panel));
    b.sphere(p(-0.5, 0.35, -0.65), 0.35, copper, None);
    b.sphere(p(0.5, 0.2, -0.65), 0.35, glass, None);
    b.sphere(p(0.05, 0.7, -0.8), 0.2, shiny, None);
    // A panel facing the camera between the light and the left wall.
    b.quad(
        p(-0.9, -0.1, -0.3),
        p(-0.45, -0.1, -0.3),
        p(-0.45, -0.1, 0.5),
        p(-0.9, -0.1, 0.5),
        panel,
        None,
    );

    let forward = p(0.0, 1.0, -0.4).normalize();
    let right = p(1.0, 0.0, 0.0);
    let camera = Camera::from_frame(
        p(0.0, -0.95, 0.35),
        right,
        right.cross(forward),
        forward,
        70.0,
        64,
        64,
        0.0,
        1.0,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 5,
            spp: 16,
        },
    )
}
