//! Lambertian reflection plus Lambertian transmission (pbrt-v4's
//! `diffusetransmission`): f = R/π for `wo`, `wi` on the same side,
//! f = T/π on opposite sides. Symmetric in wo ↔ wi and in the two sides,
//! so it needs no orientation and no radiance/importance distinction.
//!
//! Sampling: reflection with probability P_R = mean(R)/(mean(R) + mean(T))
//! (P_R = ½ when both are zero), transmission otherwise, each a cosine
//! lobe about the normal on its side: p(wi) = P_R |cos θi|/π on `wo`'s side,
//! (1 − P_R) |cos θi|/π on the other. Directional albedo R + T.
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{channel_mean, Rgb, Vec2, Vec3, INV_PI};
use crate::sampling::cosine_hemisphere;

#[derive(Clone, Debug)]
pub struct DiffuseTransmission {
    pub reflectance: Rgb,
    pub transmittance: Rgb,
}

impl DiffuseTransmission {
    pub fn new(reflectance: Rgb, transmittance: Rgb) -> DiffuseTransmission {
        DiffuseTransmission {
            reflectance,
            transmittance,
        }
    }

    /// P_R, the probability of sampling the reflection lobe.
    pub fn reflect_probability(&self) -> f32 {
        let (r, t) = (
            channel_mean(self.reflectance).max(0.0),
            channel_mean(self.transmittance).max(0.0),
        );
        if r + t > 0.0 {
            r / (r + t)
        } else {
            0.5
        }
    }
}

impl Bsdf for DiffuseTransmission {
    /// R/π on the same side, T/π across.
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        let s = wo.z * wi.z;
        if s > 0.0 {
            self.reflectance * INV_PI
        } else if s < 0.0 {
            self.transmittance * INV_PI
        } else {
            Rgb::ZERO
        }
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let s = wo.z * wi.z;
        let pr = self.reflect_probability();
        let lobe = if s > 0.0 {
            pr
        } else if s < 0.0 {
            1.0 - pr
        } else {
            0.0
        };
        lobe * wi.z.abs() * INV_PI
    }

    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, _mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let mut wi = cosine_hemisphere(u);
        if wi.z <= 0.0 {
            return None;
        }
        let reflect = uc < self.reflect_probability();
        // wi on wo's side for reflection, on the other for transmission.
        if (wo.z < 0.0) == reflect {
            wi.z = -wi.z;
        }
        let pdf = self.pdf(wo, wi);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            f: self.eval(wo, wi, Mode::Radiance),
            pdf,
            delta: false,
        })
    }

    fn albedo(&self, _wo: Vec3) -> Rgb {
        self.reflectance + self.transmittance
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::D
    }
    fn name(&self) -> &'static str {
        "diffusetransmission"
    }
}
