//! Lambertian diffuse reflection D: f = ρ/π, cosine-weighted sampling.
//! Two-sided: reflects on the side of `wo`.
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{Rgb, Vec2, Vec3, INV_PI};
use crate::sampling::cosine_hemisphere;

#[derive(Clone, Debug)]
pub struct Diffuse {
    pub reflectance: Rgb,
}

impl Diffuse {
    pub fn new(reflectance: Rgb) -> Diffuse {
        Diffuse { reflectance }
    }
}

/// The cosine lobe's density p(wi) = |cos θi|/π on `wo`'s side (zero on
/// the other), in the shading frame: Lambert's and every other diffuse
/// lobe's sampling density.
pub fn cosine_side_pdf(wo: Vec3, wi: Vec3) -> f32 {
    if wo.z * wi.z > 0.0 {
        wi.z.abs() * INV_PI
    } else {
        0.0
    }
}

/// wi from the cosine lobe on `wo`'s side ([`cosine_side_pdf`]); `None`
/// for a grazing `wo` or a sample on the horizon.
pub fn sample_cosine_side(wo: Vec3, u: Vec2) -> Option<Vec3> {
    if wo.z == 0.0 {
        return None;
    }
    let mut wi = cosine_hemisphere(u);
    if wi.z <= 0.0 {
        return None;
    }
    if wo.z < 0.0 {
        wi.z = -wi.z;
    }
    Some(wi)
}

impl Bsdf for Diffuse {
    /// f = ρ/π for `wo`, `wi` on the same side, else zero.
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        if wo.z * wi.z > 0.0 {
            self.reflectance * INV_PI
        } else {
            Rgb::ZERO
        }
    }

    /// p(wi) = |cos θi|/π on `wo`'s side ([`cosine_side_pdf`]).
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        cosine_side_pdf(wo, wi)
    }

    fn sample(&self, wo: Vec3, _uc: f32, u: Vec2, _mode: Mode) -> Option<BsdfSample> {
        let wi = sample_cosine_side(wo, u)?;
        Some(BsdfSample {
            wi,
            f: self.reflectance * INV_PI,
            pdf: wi.z.abs() * INV_PI,
            delta: false,
        })
    }

    fn albedo(&self, _wo: Vec3) -> Rgb {
        self.reflectance
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::D
    }
    fn name(&self) -> &'static str {
        "diffuse"
    }
}
