//! Diffuse area emitters, delta-position emitters (`point`: `point`,
//! `spot`) and the lecture's light sampling.
//!
//! Point sampling (docs/notation.md#lights): a point y on the emitters is
//! drawn with area density p(y) = L(y)/L, where L(y) = π·mean(L_e)·sides is
//! the radiosity (mean over RGB channels, `sides` = 2 for a two-sided
//! emitter) and L = Σ_k L(y_k)·A_k the total emitted power: first an
//! emitter with probability ∝ its power, then a point uniformly on its
//! area. Emission directions are cosine-weighted about the emitting side's
//! normal (either side with probability ½ for two-sided emitters).
//!
//! Delta-position lights take part in the same choice with their power Φ
//! (`point::PointLight::power`); their point is their position, with
//! "density" p(y) = Φ/L, the probability of choosing them (a density with
//! respect to the counting measure at that point, the same for every
//! strategy that takes the point from the light side). Emitter indices:
//! the area lights first (`lights`), then the delta lights (`points`).
//! A delta light's vertex has the zero vector as its normal: no surface,
//! no ray offset, and every density of reaching it from elsewhere,
//! |cos θ_y|/d² times a direction density, is exactly 0.
//!
//! The constant environment light (`infinite::EnvLight`, at most one: the
//! loader sums several constant ones) takes part with its power
//! πr²·4π·mean(L) and has the last index. Its "point" is a direction d
//! (uniform, p(y) = P_select/(4π), a density in solid angle), stored as
//! the normal of its vertex (`ng`; `p` is a point far out along d, for
//! the light walk the ray origin on the disc).

pub mod infinite;
pub mod point;

pub use infinite::EnvLight;
pub use point::{PointLight, Spot};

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
    /// Area emitters: indices 0..lights.len().
    pub lights: Vec<AreaLight>,
    /// Delta-position emitters: indices lights.len().. .
    pub points: Vec<PointLight>,
    /// The environment light: index lights.len() + points.len().
    pub env: Option<EnvLight>,
    dist: Distribution1D,
}

impl Lights {
    /// Errors when there is no emitter with positive power.
    pub fn new(lights: Vec<AreaLight>, points: Vec<PointLight>) -> anyhow::Result<Lights> {
        Lights::with_env(lights, points, None)
    }

    /// [`Lights::new`] with an environment light.
    pub fn with_env(
        lights: Vec<AreaLight>,
        points: Vec<PointLight>,
        env: Option<EnvLight>,
    ) -> anyhow::Result<Lights> {
        let powers: Vec<f32> = lights
            .iter()
            .map(|l| l.power())
            .chain(points.iter().map(|l| l.power()))
            .chain(env.iter().map(|e| e.power()))
            .collect();
        if powers.is_empty() || powers.iter().sum::<f32>() <= 0.0 {
            anyhow::bail!("the scene has no emitter with positive power: nothing to render (add an area light)");
        }
        Ok(Lights {
            dist: Distribution1D::new(&powers),
            lights,
            points,
            env,
        })
    }

    /// The environment light's index, if there is one.
    #[inline]
    pub fn env_index(&self) -> Option<u32> {
        self.env
            .as_ref()
            .map(|_| (self.lights.len() + self.points.len()) as u32)
    }

    /// Is emitter `light` the environment light (its vertex at infinity)?
    #[inline]
    pub fn is_infinite(&self, light: u32) -> bool {
        self.env_index() == Some(light)
    }

    /// The environment light if `light` is its index.
    #[inline]
    pub fn env_of(&self, light: u32) -> Option<&EnvLight> {
        if self.is_infinite(light) {
            self.env.as_ref()
        } else {
            None
        }
    }

    /// The delta light of index `light`, None for an area light.
    #[inline]
    pub fn delta(&self, light: u32) -> Option<&PointLight> {
        let k = light as usize;
        if k < self.lights.len() {
            None
        } else {
            self.points.get(k - self.lights.len())
        }
    }

    /// Is emitter `light` a delta-position light (no walk can hit it)?
    #[inline]
    pub fn is_delta(&self, light: u32) -> bool {
        let k = light as usize;
        k >= self.lights.len() && k < self.lights.len() + self.points.len()
    }

    /// Number of emitters of every kind.
    pub fn count(&self) -> usize {
        self.lights.len() + self.points.len() + self.env.is_some() as usize
    }

    /// Can a walk hit an emitter (an area light, or the environment that an
    /// escaping eye walk sees)? Without, the strategies C_{−1,j} produce
    /// nothing.
    pub fn hittable(&self) -> bool {
        !self.lights.is_empty() || self.env.is_some()
    }

    /// Are there delta-position lights (whose paths C_{−1,j} cannot
    /// produce)?
    pub fn has_delta(&self) -> bool {
        !self.points.is_empty()
    }

    /// L, the total emitted power.
    pub fn total_power(&self) -> f32 {
        self.dist.total
    }

    /// Draw y with p(y) = L(y)/L (the environment light: a direction d,
    /// `pdf_area` = P_select/(4π) in solid angle, the point c + 2r·d).
    pub fn sample_point(&self, shapes: &[Shape], u_select: f32, u: Vec2) -> LightSample {
        let (k, _) = self.dist.sample(u_select);
        if let Some(e) = self.env_of(k as u32) {
            let (d, pdf) = e.sample_direction(u);
            return LightSample {
                light: k as u32,
                point: SurfacePoint {
                    p: e.center + d * (2.0 * e.radius),
                    ng: d,
                    ns: d,
                },
                pdf_area: self.dist.pmf(k) * pdf,
            };
        }
        if let Some(d) = self.delta(k as u32) {
            return LightSample {
                light: k as u32,
                point: SurfacePoint {
                    p: d.position,
                    ng: Vec3::ZERO,
                    ns: Vec3::ZERO,
                },
                pdf_area: self.dist.pmf(k),
            };
        }
        let light = &self.lights[k];
        let point = shapes[light.prim as usize].sample_uniform(u);
        LightSample {
            light: k as u32,
            point,
            pdf_area: self.pdf_point(k as u32),
        }
    }

    /// p(y) = L(y)/L for a point on emitter `light` (a delta light: its
    /// selection probability Φ/L).
    pub fn pdf_point(&self, light: u32) -> f32 {
        if let Some(e) = self.env_of(light) {
            return self.dist.pmf(light as usize) * e.pdf_direction();
        }
        if self.is_delta(light) {
            return self.dist.pmf(light as usize);
        }
        let l = &self.lights[light as usize];
        self.dist.pmf(light as usize) / l.area
    }

    /// L_e(y, ω): the radiance leaving emitter `light` at a point with
    /// geometric normal `n` in direction `w` (zero behind a one-sided one).
    pub fn radiance(&self, light: u32, n: Vec3, w: Vec3) -> Rgb {
        if let Some(e) = self.env_of(light) {
            return e.radiance;
        }
        if self.is_delta(light) {
            // no surface: an eye walk never reaches it
            return Rgb::ZERO;
        }
        let l = &self.lights[light as usize];
        if l.two_sided || n.dot(w) > 0.0 {
            l.radiance
        } else {
            Rgb::ZERO
        }
    }

    /// What x_0 sends along the edge towards unit `w`, as the pair whose
    /// product is the emitted flux per unit solid angle and source
    /// measure: (L_e(y, w), |n·w|) for an area light, (I(w), 1) for a
    /// delta light (`point`), (L, 1) for the environment light (whose
    /// edge's only cosine is at z_1).
    #[inline]
    pub fn emission(&self, light: u32, n: Vec3, w: Vec3) -> (Rgb, f32) {
        if let Some(e) = self.env_of(light) {
            return (e.radiance, 1.0);
        }
        match self.delta(light) {
            Some(d) => (d.intensity_towards(w), 1.0),
            None => (self.radiance(light, n, w), n.dot(w).abs()),
        }
    }

    /// A cosine-weighted emission direction at a point with normal `n`,
    /// with its solid-angle density (a delta light: its own,
    /// `PointLight::sample_direction`; the environment light with
    /// direction `n` = d: the ray direction −d and, standing in for the
    /// density, the disc density 1/(πr²) of its origin, which
    /// `EnvLight::sample_disc(d, u)` draws with the same `u`).
    pub fn sample_direction(&self, light: u32, n: Vec3, u: Vec2) -> (Vec3, f32) {
        if let Some(e) = self.env_of(light) {
            return (-n, e.disc_pdf());
        }
        if let Some(d) = self.delta(light) {
            return d.sample_direction(u);
        }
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

    /// Solid-angle density of `sample_direction` producing `w` (the
    /// environment light: 1/(πr²) for w = −n, the stand-in of
    /// `sample_direction`; its first hit's area density is
    /// `EnvLight::pdf_first_hit`).
    pub fn pdf_direction(&self, light: u32, n: Vec3, w: Vec3) -> f32 {
        if let Some(e) = self.env_of(light) {
            return e.disc_pdf();
        }
        if let Some(d) = self.delta(light) {
            return d.pdf_direction(w);
        }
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
