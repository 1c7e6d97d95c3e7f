//! The constant-radiance environment light: pbrt-v4's `infinite` light
//! with a constant `L` (docs/notation.md#the-environment-light).
//!
//! Radiance L arrives at every scene point from every direction not
//! blocked by geometry. Its vertex z_0 lies "at infinity": it is a unit
//! direction d (from the scene towards the light), and the measure of z_0
//! is the solid angle of d. With the scene's bounding sphere (centre c,
//! radius r; it contains the geometry and the lens, `SceneBuilder::build`):
//! - **next-event estimation** (C_{0,j}) samples d uniformly on the sphere
//!   of directions, p(d) = 1/(4π) (times the light's selection
//!   probability). Uniform rather than cosine about y_j's normal: the
//!   light walk must sample z_0 with the same density before any y_j
//!   exists, and the product-form MIS densities need one p→(z_0) for
//!   every strategy;
//! - a **light walk** starts with the same d, then a point uniformly on
//!   the disc of radius r through c + r·d perpendicular to d (density
//!   1/(πr²)), and traces the ray in direction −d. The first hit z_1 then
//!   has area density p→(z_1) = |cos θ_1|/(πr²): no 1/d² term, as the
//!   rays are parallel;
//! - an **eye walk** that escapes (its ray hits nothing) reaches z_0 with
//!   the solid-angle density of its last direction (BSDF density times
//!   P_j, or the camera's direction density), p←(z_0);
//! - the geometric factor of the edge z_0—z_1 is |cos θ_1| alone.
//!
//! Its power for light selection is the flux through the sphere,
//! Φ = πr² · 4π · mean(L) (all directions, each through the disc).

use crate::math::{channel_mean, Frame, Rgb, Vec2, Vec3, PI};
use crate::sampling::{concentric_disk, uniform_sphere, uniform_sphere_pdf};

/// A constant environment light around the bounding sphere (c, r).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvLight {
    /// L (per channel), `scale` already applied.
    pub radiance: Rgb,
    /// Centre c of the scene's bounding sphere.
    pub center: Vec3,
    /// Its radius r.
    pub radius: f32,
}

impl EnvLight {
    /// Φ = πr² · 4π · mean(L).
    pub fn power(&self) -> f32 {
        PI * self.radius * self.radius * 4.0 * PI * channel_mean(self.radiance)
    }

    /// A direction d towards the light, uniform on the sphere, with its
    /// solid-angle density 1/(4π).
    pub fn sample_direction(&self, u: Vec2) -> (Vec3, f32) {
        (uniform_sphere(u), uniform_sphere_pdf())
    }

    /// Solid-angle density of [`EnvLight::sample_direction`]: 1/(4π).
    pub fn pdf_direction(&self) -> f32 {
        uniform_sphere_pdf()
    }

    /// The origin of a light-walk ray for direction d (travelling along
    /// −d): a point uniformly on the disc of radius r through c + r·d
    /// perpendicular to d, with its area density 1/(πr²).
    pub fn sample_disc(&self, d: Vec3, u: Vec2) -> (Vec3, f32) {
        let q = concentric_disk(u) * self.radius;
        let f = Frame::from_normal(d);
        let o = self.center + d * self.radius + f.s * q.x + f.t * q.y;
        (o, self.disc_pdf())
    }

    /// 1/(πr²), the density of [`EnvLight::sample_disc`].
    pub fn disc_pdf(&self) -> f32 {
        1.0 / (PI * self.radius * self.radius)
    }

    /// p→(z_1): the area density with which a light walk from direction
    /// `d` reaches a point with geometric normal `ng`, |ng·d|/(πr²).
    pub fn pdf_first_hit(&self, ng: Vec3, d: Vec3) -> f64 {
        ng.dot(d).abs() as f64 * self.disc_pdf() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Disc origins lie on the tangent plane at c + r·d, within r of its
    /// centre, so every ray along −d starts outside the bounding sphere.
    #[test]
    fn disc_points_lie_on_the_tangent_disc() {
        let e = EnvLight {
            radiance: Rgb::ONE,
            center: Vec3::new(1.0, -2.0, 0.5),
            radius: 3.0,
        };
        let mut s = crate::rng::Sampler::new(&[5]);
        for _ in 0..1000 {
            let (d, _) = e.sample_direction(s.next_2d());
            let (o, p) = e.sample_disc(d, s.next_2d());
            let rel = o - e.center;
            assert!((rel.dot(d) - 3.0).abs() < 1e-4);
            assert!((rel - d * 3.0).length() <= 3.0 + 1e-4);
            assert!((p - 1.0 / (PI * 9.0)).abs() < 1e-7);
        }
        let phi = e.power() as f64;
        let want = std::f64::consts::PI.powi(2) * 4.0 * 9.0;
        assert!((phi - want).abs() < 1e-4 * want);
    }
}
