//! Rough dielectric: Trowbridge–Reitz (GGX) microfacet reflection and
//! refraction after Walter, Marschner, Li & Torrance 2007 ("Microfacet
//! models for refraction through rough surfaces"), with visible-normal
//! sampling (`microfacet`).
//!
//! Orientation as [`super::Dielectric`]: `wo.z > 0` is outside (index 1),
//! `wo.z < 0` inside (index `eta`); η′ = η_t/η_i seen from `wo` (`eta`
//! from outside, 1/`eta` from inside).
//! - Reflection (wo, wi on one side): h = normalize(wo + wi) turned to
//!   +z, f_r = D(h) G(wo, wi) F(|wo·h|) / (4 |cos θo| |cos θi|).
//! - Transmission: the generalized half vector h = normalize(wo + η′ wi)
//!   turned to +z (Walter's eq. 16), f_t = (1 − F) D(h) G(wo, wi)
//!   |wi·h| |wo·h| / (|cos θi| |cos θo| (wi·h + wo·h/η′)²), times 1/η′² in
//!   `Mode::Radiance` (as the smooth dielectric). Microfacets that face
//!   away from wo or wi give zero.
//! - Sampling: h from the visible normals of wo (of −wo when wo is
//!   inside, so that h.z > 0), reflection with probability F(|wo·h|),
//!   refraction (Snell about h) otherwise. pdf: D_wo(h) F / (4 |wo·h|) for
//!   reflection, D_wo(h) (1 − F) |wi·h| / (wi·h + wo·h/η′)² for
//!   transmission (the Jacobian ∂h/∂wi of the generalized half vector),
//!   with D_wo(h) = G1(wo) |wo·h| D(h) / |cos θo|.
//! - `albedo` returns 1, an upper bound (single scattering loses energy
//!   at high roughness): it only sets the continuation probability.
use super::dielectric::fresnel_dielectric;
use super::{Bsdf, BsdfSample, Microfacet, MicrofacetKind, Mode, VertexClass};
use crate::math::{Rgb, Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct RoughDielectric {
    pub distribution: Microfacet,
    pub eta: f32,
}

/// The microfacet normal of a (wo, wi) pair and whether it is a
/// reflection, with η′; None when no microfacet connects them.
struct Half {
    h: Vec3,
    reflect: bool,
    etap: f32,
}

impl RoughDielectric {
    /// GGX of roughness `alpha`, index of refraction `eta` (≠ 1).
    pub fn new(alpha: f32, eta: f32) -> RoughDielectric {
        assert!(
            eta.is_finite() && eta > 0.0 && eta != 1.0,
            "RoughDielectric: eta must be positive and not 1, got {eta}"
        );
        RoughDielectric {
            distribution: Microfacet::new(MicrofacetKind::Ggx, alpha),
            eta,
        }
    }

    fn etap(&self, wo: Vec3) -> f32 {
        if wo.z > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        }
    }

    fn half(&self, wo: Vec3, wi: Vec3) -> Option<Half> {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 || !wo.is_finite() || !wi.is_finite() {
            return None;
        }
        let reflect = co * ci > 0.0;
        let etap = if reflect { 1.0 } else { self.etap(wo) };
        let h = wo + wi * etap;
        if h.length_squared() == 0.0 {
            return None;
        }
        let h = h.normalize();
        let h = if h.z < 0.0 { -h } else { h };
        // The microfacet must face wo's and wi's sides.
        if h.dot(wo) * co <= 0.0 || h.dot(wi) * ci <= 0.0 {
            return None;
        }
        Some(Half {
            h,
            reflect,
            etap: self.etap(wo),
        })
    }

    /// D_wo(h) = G1(wo) |wo·h| D(h) / |cos θo|.
    fn visible_pdf(&self, wo: Vec3, h: Vec3) -> f32 {
        let md = &self.distribution;
        md.g1(wo) * wo.dot(h).abs() * md.d(h) / wo.z.abs()
    }
}

/// Refraction of `wo` about the normal `n` (on `wo`'s side) with relative
/// index `etap` = η_t/η_i; None under total internal reflection.
fn refract(wo: Vec3, n: Vec3, etap: f32) -> Option<Vec3> {
    let cos_i = wo.dot(n);
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (etap * etap);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wo / etap + n * (cos_i / etap - cos_t))
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

impl Bsdf for RoughDielectric {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: Mode) -> Rgb {
        let Some(Half { h, reflect, etap }) = self.half(wo, wi) else {
            return Rgb::ZERO;
        };
        let md = &self.distribution;
        let f = fresnel_dielectric(wo.dot(h).abs(), etap);
        let v = if reflect {
            md.d(h) * md.g(wo, wi) * f / (4.0 * wo.z * wi.z).abs()
        } else {
            let denom = wi.dot(h) + wo.dot(h) / etap;
            let t = (1.0 - f) * md.d(h) * md.g(wo, wi) * (wi.dot(h) * wo.dot(h)).abs()
                / (wi.z * wo.z * denom * denom).abs();
            match mode {
                Mode::Radiance => t / (etap * etap),
                Mode::Importance => t,
            }
        };
        Rgb::splat(finite_or_zero(v))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(Half { h, reflect, etap }) = self.half(wo, wi) else {
            return 0.0;
        };
        let f = fresnel_dielectric(wo.dot(h).abs(), etap);
        let p = if reflect {
            self.visible_pdf(wo, h) * f / (4.0 * wo.dot(h).abs())
        } else {
            let denom = wi.dot(h) + wo.dot(h) / etap;
            self.visible_pdf(wo, h) * (1.0 - f) * wi.dot(h).abs() / (denom * denom)
        };
        finite_or_zero(p)
    }

    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let up = if wo.z > 0.0 { wo } else { -wo };
        let h = self.distribution.sample_h(up, u);
        // The normal on wo's side.
        let n = if wo.z > 0.0 { h } else { -h };
        if wo.dot(n) <= 0.0 {
            return None;
        }
        let etap = self.etap(wo);
        let f = fresnel_dielectric(wo.dot(n), etap);
        let reflect = uc < f;
        let wi = if reflect {
            2.0 * wo.dot(n) * n - wo
        } else {
            refract(wo, n, etap)?
        };
        // A reflection below the horizon (or a refraction above it) is a
        // lost sample: its density belongs to the other lobe.
        if (wi.z * wo.z > 0.0) != reflect {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0) {
            return None;
        }
        Some(BsdfSample {
            wi,
            f: self.eval(wo, wi, mode),
            pdf,
            delta: false,
        })
    }

    fn albedo(&self, _wo: Vec3) -> Rgb {
        Rgb::ONE
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::G
    }
    fn name(&self) -> &'static str {
        "roughdielectric"
    }
}
