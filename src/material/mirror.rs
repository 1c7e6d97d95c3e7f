//! Ideal mirror S_M (delta BRDF) with RGB reflectance, no Fresnel.
use super::{Bsdf, BsdfSample, Mode};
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

impl Bsdf for Mirror {
    fn eval(&self, _wo: Vec3, _wi: Vec3, _mode: Mode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _wo: Vec3, _wi: Vec3) -> f32 {
        0.0
    }
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, _mode: Mode) -> Option<BsdfSample> {
        let _ = (wo, uc, u);
        todo!("materials helper")
    }
    fn albedo(&self, _wo: Vec3) -> Rgb {
        self.reflectance
    }
    fn is_delta(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "mirror"
    }
}
