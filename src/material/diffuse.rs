//! Lambertian diffuse reflection D: f = ρ/π, cosine-weighted sampling.
use super::{Bsdf, BsdfSample, Mode};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Diffuse {
    pub reflectance: Rgb,
}

impl Diffuse {
    pub fn new(reflectance: Rgb) -> Diffuse {
        Diffuse { reflectance }
    }
}

impl Bsdf for Diffuse {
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
    fn albedo(&self, _wo: Vec3) -> Rgb {
        self.reflectance
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn name(&self) -> &'static str {
        "diffuse"
    }
}
