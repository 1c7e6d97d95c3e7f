//! Sum of non-delta lobes (e.g. diffuse + Phong floor, diffuse + glossy
//! plates): f = Σ f_k, sampled by choosing a lobe with probability
//! proportional to its albedo (max channel), pdf = the mixture density.
use super::{Bsdf, BsdfSample, Mode};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Debug)]
pub struct Sum {
    pub lobes: Vec<Box<dyn Bsdf>>,
}

impl Sum {
    pub fn new(lobes: Vec<Box<dyn Bsdf>>) -> Sum {
        Sum { lobes }
    }
}

impl Bsdf for Sum {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: Mode) -> Rgb {
        let _ = (wo, wi, mode);
        todo!("materials helper")
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let _ = (wo, wi);
        todo!("materials helper")
    }
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        let _ = (wo, uc, u, mode);
        todo!("materials helper")
    }
    fn albedo(&self, wo: Vec3) -> Rgb {
        self.lobes.iter().map(|l| l.albedo(wo)).sum()
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn name(&self) -> &'static str {
        "sum"
    }
}
