//! Materials (BSDFs), one file each, behind the [`Bsdf`] trait.
//!
//! All directions are in the local shading frame (z = shading normal) and
//! point away from the surface: `wo` towards where the walk came from, `wi`
//! the sampled / queried direction. Two-sided handling: opaque materials
//! (diffuse, Phong, conductor, mirror, their sums) are two-sided: they
//! reflect on whichever side `wo` lies, i.e. they act as if the normal were
//! flipped to `wo`'s side; `wo` and `wi` on opposite sides give zero. The
//! smooth and the rough dielectric are oriented: `wo.z > 0` is outside
//! (index 1), `wo.z < 0` inside (index `eta`). Diffuse transmission
//! reflects on `wo`'s side and transmits to the other, symmetrically.
//!
//! Delta lobes (mirror, dielectric) follow pbrt's convention: `sample`
//! returns `delta = true`, `pdf` = the discrete probability of the chosen
//! lobe, and `f` such that `f·|cos θi| / pdf` is the sample's throughput
//! weight; `eval` and `pdf` return zero for them.

pub mod coated_diffuse;
pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod diffuse_transmission;
pub mod microfacet;
pub mod mirror;
pub mod phong;
pub mod rough_dielectric;
pub mod sum;
pub mod texture;

pub use coated_diffuse::{coated_diffuse, CoatedBase};
pub use conductor::Conductor;
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use diffuse_transmission::DiffuseTransmission;
pub use microfacet::{Microfacet, MicrofacetKind};
pub use mirror::Mirror;
pub use phong::Phong;
pub use rough_dielectric::RoughDielectric;
pub use sum::Sum;

use crate::math::{Rgb, Vec2, Vec3};

/// Heckbert's vertex classes of a scattering event: diffuse, glossy,
/// specular (delta). L and E, the path's end points, are not material
/// classes (`lpe::Symbol`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VertexClass {
    D,
    G,
    S,
}

/// Which quantity a walk carries: radiance (eye subpath) or importance
/// (light subpath). Only refraction treats them differently (the 1/η²
/// radiance scaling, pbrt-v4's `TransportMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Radiance,
    Importance,
}

/// One sampled direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Sampled direction (local frame, unit).
    pub wi: Vec3,
    /// BSDF value f(wo, wi) (for delta lobes see the module doc).
    pub f: Rgb,
    /// Density of `wi` in solid angle; for delta lobes the discrete
    /// probability of the lobe.
    pub pdf: f32,
    pub delta: bool,
}

pub trait Bsdf: Send + Sync + std::fmt::Debug {
    /// f(wo, wi) · (no cosine). Zero for delta materials.
    fn eval(&self, wo: Vec3, wi: Vec3, mode: Mode) -> Rgb;
    /// Solid-angle density with which `sample(wo, …)` returns `wi`. Zero
    /// for delta materials.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32;
    /// `(eval(wo, wi, mode), pdf(wo, wi))` in one call, bit-identical to
    /// the two calls: a connection needs both at its ends, and materials
    /// whose value and density share work (Phong's cos^n α, a sum's lobe
    /// albedos) override it.
    #[inline]
    fn eval_pdf(&self, wo: Vec3, wi: Vec3, mode: Mode) -> (Rgb, f32) {
        (self.eval(wo, wi, mode), self.pdf(wo, wi))
    }
    /// `(pdf(wo, wi), albedo(wo))` in one call, bit-identical to the two
    /// calls: a reverse density pdf← needs the density and P_j of the same
    /// arrival direction (a sum shares its lobe albedos).
    #[inline]
    fn pdf_albedo(&self, wo: Vec3, wi: Vec3) -> (f32, Rgb) {
        (self.pdf(wo, wi), self.albedo(wo))
    }
    /// Sample `wi` given `wo`, from `uc ∈ [0,1)` (lobe choice) and
    /// `u ∈ [0,1)²`. `None` when no direction can be produced.
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample>;
    /// Directional albedo ∫ f(wo, wi) |cos θi| dωi per channel (for the
    /// dielectric: R + T = 1, the importance-mode value). The lecture's
    /// continuation probability is P_j = min(1, max_channel(albedo)).
    fn albedo(&self, wo: Vec3) -> Rgb;
    /// True when every lobe is a delta (mirror, smooth dielectric).
    fn is_delta(&self) -> bool;
    /// Heckbert's class of the scattering event at a vertex of this
    /// material (src/lpe, README "Path classes"), for the path through it
    /// with `wo` towards the eye end and `wi` towards the light end (local
    /// frame). Every material but [`Sum`] has one class and ignores the
    /// directions: Lambert and diffuse transmission D; Phong, the rough
    /// conductor and the rough dielectric G at every roughness (no
    /// threshold: S means a delta lobe, the paths no connection can make);
    /// the mirror and the smooth dielectric S.
    fn class_at(&self, wo: Vec3, wi: Vec3) -> VertexClass;
    /// True when [`Bsdf::class_at`] depends on the directions (a [`Sum`]):
    /// only then does a classifier compute them.
    fn class_depends_on_directions(&self) -> bool {
        false
    }
    /// Short name for listings ("diffuse", "phong", ...).
    fn name(&self) -> &'static str;
}

/// A shared BSDF is that BSDF: every method delegates, so a lobe built
/// once (a conductor with its albedo table, say) can sit in many [`Sum`]s
/// that are built per surface point (`scene::textured`).
impl<B: Bsdf + ?Sized> Bsdf for std::sync::Arc<B> {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: Mode) -> Rgb {
        (**self).eval(wo, wi, mode)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        (**self).pdf(wo, wi)
    }
    fn eval_pdf(&self, wo: Vec3, wi: Vec3, mode: Mode) -> (Rgb, f32) {
        (**self).eval_pdf(wo, wi, mode)
    }
    fn pdf_albedo(&self, wo: Vec3, wi: Vec3) -> (f32, Rgb) {
        (**self).pdf_albedo(wo, wi)
    }
    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        (**self).sample(wo, uc, u, mode)
    }
    fn albedo(&self, wo: Vec3) -> Rgb {
        (**self).albedo(wo)
    }
    fn is_delta(&self) -> bool {
        (**self).is_delta()
    }
    fn class_at(&self, wo: Vec3, wi: Vec3) -> VertexClass {
        (**self).class_at(wo, wi)
    }
    fn class_depends_on_directions(&self) -> bool {
        (**self).class_depends_on_directions()
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
}
