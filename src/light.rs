//! Diffuse area emitters and the lecture's light sampling.
//!
//! Point sampling (docs/notation.md#lights): a point y on the emitters is
//! drawn with area density p(y) = L(y)/L, where L(y) = π·mean(L_e)·sides is
//! the radiosity (mean over RGB channels, `sides` = 2 for a two-sided
//! emitter) and L = Σ_k L(y_k)·A_k the total emitted power: first an
//! emitter with probability ∝ its power, then a point uniformly on its
//! area. Emission directions are cosine-weighted about the emitting side's
//! normal (either side with probability ½ for two-sided emitters).

use crate::geometry::{Shape, SurfacePoint};
use crate::math::{channel_mean, Frame, Rgb, Vec2, Vec3, INV_PI, PI};
use crate::sampling::{cosine_hemisphere, Distribution1D};

/// One emitter: a primitive with constant radiance L_e.
#[derive(Clone, Debug)]
pub struct AreaLight {
    pub prim: u32,
    pub radiance: Rgb,
    pub two_sided: bool,
    pub area: f32,
}

impl AreaLight {
    fn sides(&self) -> f32 {
        if self.two_sided {
            2.0
        } else {
            1.0
        }
    }
    /// Emitted power Φ = π · mean(L_e) · A · sides.
    pub fn power(&self) -> f32 {
        PI * channel_mean(self.radiance) * self.area * self.sides()
    }
}

/// A sampled emitter point y with its density p(y) = L(y)/L.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub light: u32,
    pub point: SurfacePoint,
    pub pdf_area: f32,
}

/// All emitters of a scene.
#[derive(Clone, Debug)]
pub struct Lights {
    pub lights: Vec<AreaLight>,
    dist: Distribution1D,
}

impl Lights {
    /// Errors when there is no emitter with positive power.
    pub fn new(lights: Vec<AreaLight>) -> anyhow::Result<Lights> {
        let powers: Vec<f32> = lights.iter().map(|l| l.power()).collect();
        if lights.is_empty() || powers.iter().sum::<f32>() <= 0.0 {
            anyhow::bail!("the scene has no emitter with positive power: nothing to render (add an area light)");
        }
        Ok(Lights {
            dist: Distribution1D::new(&powers),
            lights,
        })
    }

    /// L, the total emitted power.
    pub fn total_power(&self) -> f32 {
        self.dist.total
    }

    /// Draw y with p(y) = L(y)/L.
    pub fn sample_point(&self, shapes: &[Shape], u_select: f32, u: Vec2) -> LightSample {
        let (k, _) = self.dist.sample(u_select);
        let light = &self.lights[k];
        let point = shapes[light.prim as usize].sample_uniform(u);
        LightSample {
            light: k as u32,
            point,
            pdf_area: self.pdf_point(k as u32),
        }
    }

    /// p(y) = L(y)/L for a point on emitter `light`.
    pub fn pdf_point(&self, light: u32) -> f32 {
        let l = &self.lights[light as usize];
        self.dist.pmf(light as usize) / l.area
    }

    /// L_e(y, ω): the radiance leaving emitter `light` at a point with
    /// geometric normal `n` in direction `w` (zero behind a one-sided one).
    pub fn radiance(&self, light: u32, n: Vec3, w: Vec3) -> Rgb {
        let l = &self.lights[light as usize];
        if l.two_sided || n.dot(w) > 0.0 {
            l.radiance
        } else {
            Rgb::ZERO
        }
    }

    /// A cosine-weighted emission direction at a point with normal `n`,
    /// with its solid-angle density.
    pub fn sample_direction(&self, light: u32, n: Vec3, u: Vec2) -> (Vec3, f32) {
        let l = &self.lights[light as usize];
        let (n, u, scale) = if l.two_sided {
            if u.x < 0.5 {
                (n, Vec2::new(u.x * 2.0, u.y), 0.5)
            } else {
                (-n, Vec2::new((u.x - 0.5) * 2.0, u.y), 0.5)
            }
        } else {
            (n, u, 1.0)
        };
        let local = cosine_hemisphere(u);
        let w = Frame::from_normal(n).to_world(local);
        (w, local.z * INV_PI * scale)
    }

    /// Solid-angle density of `sample_direction` producing `w`.
    pub fn pdf_direction(&self, light: u32, n: Vec3, w: Vec3) -> f32 {
        let l = &self.lights[light as usize];
        let c = n.dot(w);
        if l.two_sided {
            c.abs() * INV_PI * 0.5
        } else if c > 0.0 {
            c * INV_PI
        } else {
            0.0
        }
    }
}
