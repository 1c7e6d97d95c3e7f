//! Smooth dielectric (delta BSDF): Fresnel reflection and refraction with
//! index of refraction `eta` (inside / outside). Reflection is chosen with
//! probability F, refraction with 1 − F.
//!
//! Orientation: `wo.z > 0` is outside (index 1), `wo.z < 0` inside (index
//! `eta`). The relative index across the interface seen from `wo` is
//! η = η_t/η_i (`eta` from outside, 1/`eta` from inside). Throughput weights
//! f|cos θi|/pdf: 1 for reflection; for refraction 1 in `Mode::Importance`
//! and 1/η² in `Mode::Radiance` (radiance is compressed into the denser
//! medium's smaller solid angle).
use super::mirror::reflect_z;
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Dielectric {
    pub eta: f32,
}

impl Dielectric {
    pub fn new(eta: f32) -> Dielectric {
        assert!(
            eta.is_finite() && eta > 0.0,
            "Dielectric: eta must be positive, got {eta}"
        );
        Dielectric { eta }
    }

    /// Relative index η = η_t/η_i for light arriving from `wo`'s side.
    pub fn relative_eta(&self, wo: Vec3) -> f32 {
        if wo.z >= 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        }
    }
}

/// Exact unpolarised Fresnel reflectance of a dielectric interface,
/// F = (r_∥² + r_⊥²)/2 with r_∥ = (η cos θi − cos θt)/(η cos θi + cos θt),
/// r_⊥ = (cos θi − η cos θt)/(cos θi + η cos θt), Snell sin θt = sin θi/η;
/// `cos_i` = |cos θi| on the incident side, `eta` = η_t/η_i. Returns 1 under
/// total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.abs().min(1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_par * r_par + r_perp * r_perp)).clamp(0.0, 1.0)
}

/// Refraction of `wo` through the interface z = 0 with relative index
/// `eta` = η_t/η_i (Snell): wi = −wo/η + (cos θi/η − cos θt)·n, n the normal
/// on `wo`'s side. `None` under total internal reflection.
pub fn refract_z(wo: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = wo.z.abs();
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let side = if wo.z >= 0.0 { 1.0 } else { -1.0 };
    Some(Vec3::new(-wo.x / eta, -wo.y / eta, -side * cos_t))
}

impl Bsdf for Dielectric {
    fn eval(&self, _wo: Vec3, _wi: Vec3, _mode: Mode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _wo: Vec3, _wi: Vec3) -> f32 {
        0.0
    }
    /// Reflection with probability F (f = F/|cos θi|), refraction with 1 − F
    /// (f = (1 − F)/|cos θt|, times 1/η² in radiance mode).
    fn sample(&self, wo: Vec3, uc: f32, _u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let eta = self.relative_eta(wo);
        let f_r = fresnel_dielectric(wo.z, eta);
        if uc < f_r {
            let wi = reflect_z(wo);
            return Some(BsdfSample {
                wi,
                f: Rgb::splat(f_r / wi.z.abs()),
                pdf: f_r,
                delta: true,
            });
        }
        let wi = refract_z(wo, eta)?;
        if wi.z == 0.0 {
            return None;
        }
        let t = 1.0 - f_r;
        let scale = match mode {
            Mode::Radiance => 1.0 / (eta * eta),
            Mode::Importance => 1.0,
        };
        Some(BsdfSample {
            wi,
            f: Rgb::splat(t * scale / wi.z.abs()),
            pdf: t,
            delta: true,
        })
    }
    fn albedo(&self, _wo: Vec3) -> Rgb {
        Rgb::ONE
    }
    fn is_delta(&self) -> bool {
        true
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::S
    }
    fn name(&self) -> &'static str {
        "dielectric"
    }
}
