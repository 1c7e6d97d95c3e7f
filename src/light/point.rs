//! Delta-position emitters: pbrt-v4's `point` and `spot` lights
//! (docs/notation.md#delta-position-lights).
//!
//! A light of radiant intensity I(ω) [W/sr] at a single point x_0. In the
//! path integral it replaces the area emitter's L_e(x_0, ω)·|cos θ_0| dA
//! by I(ω) with a Dirac in position: the point is "sampled" with the
//! discrete probability of choosing the light (p(y) = Φ/L, a density with
//! respect to the counting measure at x_0), and every strategy that takes
//! x_0 from the light side carries the same Dirac, which cancels in the
//! MIS weights. A walk from the eye can never hit the point: the
//! strategies C_{−1,j} have density 0 for such paths.
//!
//! - `point`: I(ω) = I; emitted directions uniform on the sphere,
//!   p(ω) = 1/(4π); power Φ = 4π·mean(I).
//! - `spot` (axis a, cone angle θ_e = `coneangle`, falloff start
//!   θ_s = θ_e − `conedeltaangle`): I(ω) = I·smoothstep(cos θ_e, cos θ_s,
//!   a·ω) (pbrt-v4's falloff); directions uniform in the cone cos θ ≥
//!   cos θ_e, p(ω) = 1/(2π(1 − cos θ_e)); power
//!   Φ = 2π·mean(I)·((1 − cos θ_s) + (cos θ_s − cos θ_e)/2) (exact: the
//!   smoothstep over [cos θ_e, cos θ_s] integrates to half its width).

use crate::math::{channel_mean, Frame, Rgb, Vec2, Vec3, PI};
use crate::sampling::{uniform_cone, uniform_cone_pdf, uniform_sphere, uniform_sphere_pdf};

/// The cone of a spot light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Frame whose z is the spot's axis.
    pub frame: Frame,
    /// cos θ_s: full intensity inside.
    pub cos_falloff_start: f32,
    /// cos θ_e: no emission outside (and no sampled direction).
    pub cos_falloff_end: f32,
}

impl Spot {
    /// The cone around unit `axis` with total angle `cone_deg` and the
    /// falloff over its outer `delta_deg` (pbrt-v4's `coneangle`,
    /// `conedeltaangle`).
    pub fn new(axis: Vec3, cone_deg: f32, delta_deg: f32) -> Spot {
        let rad = |d: f32| d * (PI / 180.0);
        Spot {
            frame: Frame::from_normal(axis),
            cos_falloff_start: rad(cone_deg - delta_deg).cos(),
            cos_falloff_end: rad(cone_deg).cos(),
        }
    }

    /// smoothstep(cos θ_e, cos θ_s, cos θ) (pbrt-v4's falloff; a hard
    /// edge when the two are equal).
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        let (a, b) = (self.cos_falloff_end, self.cos_falloff_start);
        if a == b {
            return if cos_theta < a { 0.0 } else { 1.0 };
        }
        let t = ((cos_theta - a) / (b - a)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }

    /// ∫ falloff dω = 2π((1 − cos θ_s) + (cos θ_s − cos θ_e)/2).
    pub fn solid_angle_integral(&self) -> f32 {
        let (e, s) = (self.cos_falloff_end, self.cos_falloff_start);
        2.0 * PI * ((1.0 - s) + (s - e) * 0.5)
    }
}

/// One delta-position emitter.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    /// I (per channel), `scale` and `power` already applied.
    pub intensity: Rgb,
    /// None: a `point` light (isotropic).
    pub spot: Option<Spot>,
}

impl PointLight {
    /// Emitted power Φ = ∫ mean(I(ω)) dω.
    pub fn power(&self) -> f32 {
        let m = channel_mean(self.intensity);
        match &self.spot {
            None => 4.0 * PI * m,
            Some(s) => m * s.solid_angle_integral(),
        }
    }

    /// I(ω) towards unit `w`.
    pub fn intensity_towards(&self, w: Vec3) -> Rgb {
        match &self.spot {
            None => self.intensity,
            Some(s) => self.intensity * s.falloff(s.frame.n.dot(w)),
        }
    }

    /// An emission direction with its solid-angle density.
    pub fn sample_direction(&self, u: Vec2) -> (Vec3, f32) {
        match &self.spot {
            None => (uniform_sphere(u), uniform_sphere_pdf()),
            Some(s) => (
                s.frame.to_world(uniform_cone(u, s.cos_falloff_end)),
                uniform_cone_pdf(s.cos_falloff_end),
            ),
        }
    }

    /// Solid-angle density of [`PointLight::sample_direction`] producing `w`.
    pub fn pdf_direction(&self, w: Vec3) -> f32 {
        match &self.spot {
            None => uniform_sphere_pdf(),
            Some(s) if s.frame.n.dot(w) >= s.cos_falloff_end => uniform_cone_pdf(s.cos_falloff_end),
            Some(_) => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form power against a midpoint quadrature of I(ω) over
    /// the sphere (cos θ in 20 000 slices), for soft, hard and full cones.
    #[test]
    fn spot_power_is_the_integral_of_its_intensity() {
        for (cone, delta) in [(30.0, 5.0), (60.0, 40.0), (90.0, 0.0), (180.0, 30.0)] {
            let l = PointLight {
                position: Vec3::ZERO,
                intensity: Rgb::new(1.0, 2.0, 3.0),
                spot: Some(Spot::new(Vec3::Z, cone, delta)),
            };
            let k = 20_000;
            let mut sum = 0.0f64;
            for i in 0..k {
                let c = -1.0 + (i as f64 + 0.5) * 2.0 / k as f64;
                let s = (1.0 - c * c).max(0.0).sqrt();
                let w = Vec3::new(s as f32, 0.0, c as f32);
                sum +=
                    channel_mean(l.intensity_towards(w)) as f64 * 2.0 * std::f64::consts::PI * 2.0
                        / k as f64;
            }
            let phi = l.power() as f64;
            assert!(
                (sum - phi).abs() < 2e-3 * phi,
                "cone {cone} delta {delta}: {sum} vs {phi}"
            );
        }
        let p = PointLight {
            position: Vec3::ZERO,
            intensity: Rgb::splat(2.0),
            spot: None,
        };
        assert!((p.power() - 8.0 * PI).abs() < 1e-5);
    }

    /// The falloff is pbrt-v4's smoothstep: 1 inside θ_s, 0 outside θ_e,
    /// ½ halfway in cos θ.
    #[test]
    fn spot_falloff_is_smoothstep() {
        let s = Spot::new(Vec3::Z, 30.0, 10.0);
        let (e, st) = (s.cos_falloff_end, s.cos_falloff_start);
        assert_eq!(s.falloff(1.0), 1.0);
        assert_eq!(s.falloff(st), 1.0);
        assert_eq!(s.falloff(e), 0.0);
        assert_eq!(s.falloff(e - 0.01), 0.0);
        assert!((s.falloff(0.5 * (e + st)) - 0.5).abs() < 1e-5);
        let t = 0.25f32;
        assert!((s.falloff(e + t * (st - e)) - t * t * (3.0 - 2.0 * t)).abs() < 1e-5);
    }
}
