//! The built-in `env-furnace` and its closed form: a convex diffuse object
//! under a constant environment light (`light::infinite`,
//! docs/notation.md#the-environment-light).
//!
//! A diffuse quad of albedo ρ (a convex object: it sees no other
//! geometry) fills exactly the left half of the film: it lies in the
//! thin lens's focal plane z = F and covers x ≤ 0 of it (x ∈ [−1, 0],
//! y ∈ [−1, 1], beyond the 60° field of view), so every camera ray
//! through a left-half raster point hits it and every other escapes,
//! whatever the lens point. The radiance seen is then exact per pixel:
//! L where the ray escapes (paths of 2 vertices: camera — environment),
//! ρ·L on the quad (3 vertices: the quad receives πL from the unoccluded
//! hemisphere and reflects ρ/π of it), and nothing longer (the quad
//! cannot see itself). Image means: n = 2 gives L/2, n = 3 gives ρL/2.

use anyhow::{bail, Result};

use super::{Scene, SceneBuilder, SceneDefaults};
use crate::camera::Camera;
use crate::material::Diffuse;
use crate::math::{Rgb, Vec3};

/// Albedo ρ of the `env-furnace` quad (grey).
pub const ENV_FURNACE_ALBEDO: f32 = 0.5;
/// Environment radiance L of the `env-furnace` (grey).
pub const ENV_FURNACE_L: f32 = 1.0;
/// Focus distance F of its camera: the quad lies at z = F.
const FOCUS: f32 = 1.0;

/// The closed form of an `env-furnace` scene: per pixel and per length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvFurnace {
    /// L (per channel).
    pub radiance: Rgb,
    pub albedo: f64,
}

impl EnvFurnace {
    /// The radiance of the paths of n vertices at a pixel in the quad's
    /// half (`on_object`) or the other: L for n = 2 off the object, ρ·L
    /// for n = 3 on it, else 0; the channel mean.
    pub fn pixel(&self, on_object: bool, n: u32) -> f64 {
        let l = crate::math::channel_mean(self.radiance) as f64;
        match (on_object, n) {
            (false, 2) => l,
            (true, 3) => self.albedo * l,
            _ => 0.0,
        }
    }

    /// The image mean of the paths of n vertices: half the film each.
    pub fn per_length(&self, n: u32) -> f64 {
        0.5 * (self.pixel(false, n) + self.pixel(true, n))
    }

    /// Is pixel column `px` of a film `width` wide in the quad's half?
    pub fn on_object(&self, scene: &Scene, px: u32, py: u32) -> bool {
        // the raster x of the focal-plane point x = 0 is width/2; which
        // half the quad covers follows from the camera's right vector
        let c = &scene.camera;
        let _ = py;
        let left = c.right.x > 0.0;
        (px < c.width / 2) == left
    }
}

/// The `env-furnace` scene: quad albedo `albedo`, environment radiance
/// `radiance`, camera at the origin looking along +z (fov 60°, `size` ×
/// `size`, even, thin lens of radius `lens_radius` < 0.5 focused at F = 1).
pub fn env_furnace_with(albedo: f32, radiance: Rgb, size: u32, lens_radius: f32) -> Result<Scene> {
    if !(0.0..=1.0).contains(&albedo) {
        bail!("env-furnace albedo must lie in [0, 1], got {albedo}");
    }
    if !(radiance.min_element() >= 0.0 && radiance.max_element() > 0.0 && radiance.is_finite()) {
        bail!("env-furnace radiance must be non-negative, finite and not all zero");
    }
    if size == 0 || !size.is_multiple_of(2) {
        bail!("env-furnace film size must be even, got {size}");
    }
    if !(0.0..0.5).contains(&lens_radius) {
        bail!("env-furnace lens radius must lie in [0, 0.5), got {lens_radius}");
    }
    let mut b = SceneBuilder::new("env-furnace");
    let m = b.material("quad", Box::new(Diffuse::new(Rgb::splat(albedo))));
    let z = FOCUS;
    b.quad(
        Vec3::new(-1.0, -1.0, z),
        Vec3::new(0.0, -1.0, z),
        Vec3::new(0.0, 1.0, z),
        Vec3::new(-1.0, 1.0, z),
        m,
        None,
    );
    b.environment(radiance);
    let camera = Camera::look_at(
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::Y,
        60.0,
        size,
        size,
        lens_radius,
        FOCUS,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 5,
            spp: 16,
        },
    )
}

/// The closed form of a scene of [`env_furnace_with`].
pub fn env_furnace_closed_form(scene: &Scene) -> EnvFurnace {
    let env = scene
        .lights
        .env
        .as_ref()
        .expect("an env-furnace has an environment light");
    EnvFurnace {
        radiance: env.radiance,
        albedo: scene.materials[0].albedo(Vec3::Z).x as f64,
    }
}
