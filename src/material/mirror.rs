//! Ideal mirror S_M (delta BRDF) with RGB reflectance, no Fresnel.
//! Two-sided: reflects on the side of `wo`.
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Mirror {
    pub reflectance: Rgb,
}

impl Mirror {
    pub fn new(reflectance: Rgb) -> Mirror {
        Mirror { reflectance }
    }
}

/// Mirror direction of `w` about the local normal z: (−x, −y, z).
#[inline]
pub fn reflect_z(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}

impl Bsdf for Mirror {
    fn eval(&self, _wo: Vec3, _wi: Vec3, _mode: Mode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _wo: Vec3, _wi: Vec3) -> f32 {
        0.0
    }
    /// wi = reflect(wo), pdf = 1, f = ρ/|cos θi| so the weight f|cos|/pdf = ρ.
    fn sample(&self, wo: Vec3, _uc: f32, _u: Vec2, _mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let wi = reflect_z(wo);
        Some(BsdfSample {
            wi,
            f: self.reflectance / wi.z.abs(),
            pdf: 1.0,
            delta: true,
        })
    }
    fn albedo(&self, _wo: Vec3) -> Rgb {
        self.reflectance
    }
    fn is_delta(&self) -> bool {
        true
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::S
    }
    fn name(&self) -> &'static str {
        "mirror"
    }
}
