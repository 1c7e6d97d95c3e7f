//! Smooth dielectric (delta BSDF): Fresnel reflection and refraction with
//! index of refraction `eta` (inside / outside). Reflection is chosen with
//! probability F, refraction with 1 − F.
use super::{Bsdf, BsdfSample, Mode};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Dielectric {
    pub eta: f32,
}

impl Dielectric {
    pub fn new(eta: f32) -> Dielectric {
        Dielectric { eta }
    }
}

impl Bsdf for Dielectric {
    fn eval(&self, _wo: Vec3, _wi: Vec3, _mode: Mode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _wo: Vec3, _wi: Vec3) -> f32 {
        0.0
    }
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        let _ = (wo, uc, u, mode);
        todo!("materials helper")
    }
    fn albedo(&self, _wo: Vec3) -> Rgb {
        Rgb::ONE
    }
    fn is_delta(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "dielectric"
    }
}
