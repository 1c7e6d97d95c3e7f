//! Glossy reflection S: the normalized (energy-conserving) modified Phong
//! lobe of Lafortune & Willems, f = ρ_s (n+2)/(2π) cos^n α, α the angle
//! between wi and the mirror direction of wo.
use super::{Bsdf, BsdfSample, Mode};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Phong {
    pub reflectance: Rgb,
    pub exponent: f32,
}

impl Phong {
    pub fn new(reflectance: Rgb, exponent: f32) -> Phong {
        let _ = (reflectance, exponent);
        todo!("materials helper")
    }
}

impl Bsdf for Phong {
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        let _ = (wo, wi);
        todo!("materials helper")
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let _ = (wo, wi);
        todo!("materials helper")
    }
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, _mode: Mode) -> Option<BsdfSample> {
        let _ = (wo, uc, u);
        todo!("materials helper")
    }
    fn albedo(&self, wo: Vec3) -> Rgb {
        let _ = wo;
        todo!("materials helper")
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn name(&self) -> &'static str {
        "phong"
    }
}
