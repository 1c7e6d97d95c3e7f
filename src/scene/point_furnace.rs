//! The built-in `point-furnace` and its closed form: the furnace sphere of
//! [`super::builtin::furnace_with`] lit by a point or spot light at its
//! centre (delta positions: README "pbrt-v4", docs/notation.md#delta-position-lights).

use anyhow::{bail, Result};

use super::builtin::FURNACE_RADIUS;
use super::{Emission, Scene, SceneBuilder, SceneDefaults};
use crate::camera::Camera;
use crate::light::{PointLight, Spot};
use crate::material::Diffuse;
use crate::math::{Rgb, Vec3, PI};

/// Intensity I of the `point-furnace` light (grey): with a = ½ and R = 1
/// every pixel sees a·I/(πR²(1 − a)) = 1.
pub const POINT_FURNACE_I: f32 = PI;

/// The closed form of a delta-light furnace ([`point_furnace_with`]): a
/// light of intensity I (towards the pixels' wall points) and power Φ at
/// the centre of a closed diffuse sphere of radius R and albedo a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeltaFurnace {
    pub intensity: f64,
    pub power: f64,
    pub albedo: f64,
    pub radius: f64,
}

impl DeltaFurnace {
    /// The radiance of the paths of n vertices that a pixel sees: 0 for
    /// n = 2 (the light is behind the camera), a·I/(πR²) for n = 3 (the
    /// wall's irradiance I/R², reflected), and a^(n−2)·Φ/(4π²R²) for
    /// n ≥ 4: inside a sphere the form factor to any patch dA is
    /// dA/(4πR²), so from the second bounce on the irradiance is uniform,
    /// the mean radiosity a^(n−3)·aΦ/(4πR²) (for a point light
    /// Φ = 4πI, and every n ≥ 3 gives a^(n−2)·I/(πR²)).
    pub fn per_length(&self, n: u32) -> f64 {
        let (a, r2) = (self.albedo, self.radius * self.radius);
        match n {
            0..=2 => 0.0,
            3 => a * self.intensity / (std::f64::consts::PI * r2),
            _ => a.powi(n as i32 - 2) * self.power / (4.0 * std::f64::consts::PI.powi(2) * r2),
        }
    }

    /// Σ_{n ≥ 2} per_length(n): a·I/(πR²) + a²Φ/(4π²R²(1 − a)); for a
    /// point light a·I/(πR²(1 − a)).
    pub fn total(&self) -> f64 {
        let (a, r2) = (self.albedo, self.radius * self.radius);
        let pi = std::f64::consts::PI;
        a * self.intensity / (pi * r2) + a * a * self.power / (4.0 * pi * pi * r2 * (1.0 - a))
    }
}

/// The delta-light furnace: the closed sphere of [`furnace_with`] (radius
/// 1, diffuse albedo `albedo`) without emission, a `point` light of
/// intensity `intensity` at its centre, or with `spot` = (cone angle, cone
/// delta angle) in degrees a `spot` light pointing along −z; `le` > 0
/// makes the sphere also emit Le on both faces (the area furnace's
/// emission, for a scene with both kinds of light). The camera
/// stands at (0, 0, −0.3) looking along −z (fov 60°, 32 × 32, focus 0.5,
/// `lens_radius` < 0.3), the light behind it: no pixel sees the light, and
/// every pixel sees wall points with z < −0.6, inside any spot cone of at
/// least 60° about −z (no falloff there when cone − delta ≥ 60°).
/// Closed form: [`DeltaFurnace`] (`point_furnace_closed_form`), plus
/// Le·a^(n−2) per length n for the emission.
pub fn point_furnace_with(
    albedo: f32,
    intensity: f32,
    spot: Option<(f32, f32)>,
    le: f32,
    lens_radius: f32,
) -> Result<Scene> {
    if !(0.0..1.0).contains(&albedo) {
        bail!("furnace albedo must lie in [0, 1), got {albedo}");
    }
    if !(intensity > 0.0 && intensity.is_finite()) {
        bail!("furnace light intensity must be positive and finite, got {intensity}");
    }
    if !(0.0..0.3).contains(&lens_radius) {
        bail!("point-furnace lens radius must lie in [0, 0.3), got {lens_radius}");
    }
    let mut b = SceneBuilder::new("point-furnace");
    let m = b.material("furnace", Box::new(Diffuse::new(Rgb::splat(albedo))));
    if !(le >= 0.0 && le.is_finite()) {
        bail!("furnace emission must be non-negative and finite, got {le}");
    }
    let emission = (le > 0.0).then(|| Emission {
        radiance: Rgb::splat(le),
        two_sided: true,
    });
    b.sphere(Vec3::ZERO, FURNACE_RADIUS, m, emission);
    b.point_light(PointLight {
        position: Vec3::ZERO,
        intensity: Rgb::splat(intensity),
        spot: spot.map(|(cone, delta)| Spot::new(-Vec3::Z, cone, delta)),
    });
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, -0.3),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Y,
        60.0,
        32,
        32,
        lens_radius,
        0.5,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 8,
            spp: 16,
        },
    )
}

/// The closed form of a scene of [`point_furnace_with`] (its only light).
pub fn point_furnace_closed_form(scene: &Scene) -> DeltaFurnace {
    let l = &scene.lights.points[0];
    let albedo = scene.materials[0].albedo(Vec3::Z).x as f64;
    DeltaFurnace {
        // the pixels see the cone's full-intensity part
        intensity: l.intensity.x as f64,
        power: l.power() as f64,
        albedo,
        radius: FURNACE_RADIUS as f64,
    }
}
