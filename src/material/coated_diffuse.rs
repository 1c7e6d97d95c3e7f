//! Coated diffuse: an **analytic two-lobe approximation** of pbrt-v4's
//! `coateddiffuse` (a dielectric coat over a Lambertian base, which
//! pbrt-v4 evaluates by a stochastic random walk between the layers and
//! whose density has no closed form). This BSDF is not pbrt-v4's: it has
//! exact closed-form (or tabulated, for the coat's albedo only) f and pdf,
//! so mislab renders *this* BSDF without bias under every MIS weight.
//!
//! f = f_coat + f_base ([`Sum`] of two lobes, lobe chosen by albedo):
//! - coat (class G): Trowbridge–Reitz (GGX) reflection with the exact
//!   dielectric Fresnel F(wo·h) of index η, i.e. the rough [`Conductor`]
//!   with eta = η, k = 0 (the conductor Fresnel with k = 0 is the
//!   dielectric one for external incidence): D G F / (4 |cos θo| |cos θi|).
//! - base (class D, [`CoatedBase`]): the energy-coupled diffuse term of
//!   Ashikhmin & Shirley 2000 ("An anisotropic Phong BRDF model", JGT
//!   5(2), eq. 5):
//!   f_base = 28 ρ / (23 π) · (1 − R₀) · (1 − (1 − |cos θo|/2)⁵)
//!   · (1 − (1 − |cos θi|/2)⁵), R₀ = ((η − 1)/(η + 1))²,
//!   whose directional albedo is closed-form:
//!   a_base(wo) = ρ (1 − R₀) (1 − (1 − |cos θo|/2)⁵)
//!   (∫₀¹ (1 − (1 − c/2)⁵) 2c dc = 23/28). Under Schlick's Fresnel the sum
//!   with a coat of albedo ≤ F(cos θo) is ≤ 1 (their argument); with the
//!   exact Fresnel and GGX coat the white-furnace test measures it
//!   (tests/it/coated_diffuse.rs).
//! - Symmetric in (wo, wi) (reciprocal); two-sided: both lobes reflect on
//!   the side of `wo`. Sampling: the base by the cosine density |cos θi|/π.
//! - Not modelled (pbrt-v4's random-walk parameters): the layer
//!   `thickness`, the medium `albedo` and `g`, `maxdepth`, `nsamples`.
//! - A smooth coat (pbrt-v4's default roughness 0, a delta lobe, which a
//!   [`Sum`] cannot hold) gets α = [`COAT_MIN_ALPHA`].
use super::diffuse::{cosine_side_pdf, sample_cosine_side};
use super::{Bsdf, BsdfSample, Conductor, Microfacet, MicrofacetKind, Mode, Sum, VertexClass};
use crate::math::{Rgb, Vec2, Vec3, INV_PI};

/// The coat's smallest roughness α: pbrt-v4's smooth threshold (smaller α,
/// including roughness 0, is raised to it).
pub const COAT_MIN_ALPHA: f32 = 1e-3;

/// Normal-incidence Fresnel reflectance R₀ = ((η − 1)/(η + 1))².
pub fn r0(eta: f32) -> f32 {
    let r = (eta - 1.0) / (eta + 1.0);
    r * r
}

/// 1 − (1 − c/2)⁵, Ashikhmin–Shirley's diffuse angular factor.
fn as_factor(c: f32) -> f32 {
    let t = 1.0 - 0.5 * c.abs().min(1.0);
    let t2 = t * t;
    1.0 - t2 * t2 * t
}

/// The coat and base lobes as a [`Sum`] (coat first): reflectance ρ of the
/// base, coat roughness α (raised to [`COAT_MIN_ALPHA`]), coat index η.
pub fn coated_diffuse(reflectance: Rgb, alpha: f32, eta: f32) -> Sum {
    assert!(
        eta.is_finite() && eta > 0.0,
        "coated diffuse: eta must be positive, got {eta}"
    );
    let coat = Conductor::new(
        Microfacet::new(MicrofacetKind::Ggx, alpha.max(COAT_MIN_ALPHA)),
        Rgb::splat(eta),
        Rgb::ZERO,
    );
    Sum::new(vec![
        Box::new(coat),
        Box::new(CoatedBase::new(reflectance, eta)),
    ])
}

/// Ashikhmin–Shirley's coupled diffuse lobe under a coat of index η (see
/// the module doc for f and its albedo).
#[derive(Clone, Debug)]
pub struct CoatedBase {
    pub reflectance: Rgb,
    pub eta: f32,
    /// 28 ρ (1 − R₀) / (23 π).
    scale: Rgb,
}

impl CoatedBase {
    pub fn new(reflectance: Rgb, eta: f32) -> CoatedBase {
        let scale = reflectance * (28.0 / 23.0 * INV_PI * (1.0 - r0(eta)));
        CoatedBase {
            reflectance,
            eta,
            scale,
        }
    }
}

impl Bsdf for CoatedBase {
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        if wo.z * wi.z > 0.0 {
            self.scale * (as_factor(wo.z) * as_factor(wi.z))
        } else {
            Rgb::ZERO
        }
    }

    /// p(wi) = |cos θi|/π on `wo`'s side.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        cosine_side_pdf(wo, wi)
    }

    fn sample(&self, wo: Vec3, _uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if !wo.is_finite() {
            return None;
        }
        let wi = sample_cosine_side(wo, u)?;
        Some(BsdfSample {
            wi,
            f: self.eval(wo, wi, mode),
            pdf: wi.z.abs() * INV_PI,
            delta: false,
        })
    }

    /// a(wo) = ρ (1 − R₀) (1 − (1 − |cos θo|/2)⁵), exact.
    fn albedo(&self, wo: Vec3) -> Rgb {
        self.reflectance * ((1.0 - r0(self.eta)) * as_factor(wo.z))
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::D
    }
    fn name(&self) -> &'static str {
        "coatedbase"
    }
}
