//! Rough conductor: microfacet BRDF (Beckmann or GGX) with the conductor
//! Fresnel term from complex index eta + i k per RGB channel.
use super::{Bsdf, BsdfSample, Microfacet, Mode};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Debug)]
pub struct Conductor {
    pub distribution: Microfacet,
    pub eta: Rgb,
    pub k: Rgb,
}

impl Conductor {
    /// Builds the conductor and its tabulated directional albedo.
    pub fn new(distribution: Microfacet, eta: Rgb, k: Rgb) -> Conductor {
        let _ = (distribution, eta, k);
        todo!("materials helper")
    }
}

impl Bsdf for Conductor {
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
        "conductor"
    }
}
