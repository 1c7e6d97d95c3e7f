//! Materials whose reflectance is an image texture, and the BSDF at a
//! surface point ([`Scene::bsdf`]).
//!
//! A textured material keeps, per material index, the texture and the kind
//! of BSDF its looked-up reflectance ρ(uv) feeds: a Lambertian `diffuse`,
//! or the analytic two-lobe `coateddiffuse` stand-in
//! ([`crate::material::coated_diffuse`]) with its coat's α and η. The
//! looked-up value is clamped to [0, 1] per channel, as pbrt-v4's diffuse
//! and coated-diffuse materials clamp the reflectance they evaluate. The
//! BSDF is built per lookup, so its f, pdf and sampling are those of the
//! constant-reflectance material with ρ = ρ(uv): every strategy's density
//! stays exact.

use std::sync::Arc;

use super::Scene;
use crate::material::coated_diffuse::{coat, coated_diffuse_on};
use crate::material::texture::ImageTexture;
use crate::material::{Bsdf, Conductor, Diffuse, Sum};
use crate::math::{Rgb, Vec2};

/// The BSDF a textured reflectance feeds.
#[derive(Clone, Debug)]
pub enum TexturedKind {
    /// Lambertian, f = ρ/π.
    Diffuse,
    /// The coated-diffuse stand-in with coat roughness `alpha` (already
    /// raised to its minimum) and coat index `eta`, and its coat lobe,
    /// built once (it tabulates its albedo) and shared by the BSDFs built
    /// per lookup.
    CoatedDiffuse {
        alpha: f32,
        eta: f32,
        coat: Arc<Conductor>,
    },
}

/// A material whose reflectance is an image texture.
#[derive(Clone, Debug)]
pub struct TexturedMaterial {
    pub texture: Arc<ImageTexture>,
    pub kind: TexturedKind,
}

impl TexturedKind {
    /// The coated-diffuse kind, its coat built here.
    pub fn coated_diffuse(alpha: f32, eta: f32) -> TexturedKind {
        TexturedKind::CoatedDiffuse {
            alpha,
            eta,
            coat: Arc::new(coat(alpha, eta)),
        }
    }
}

/// Equal when the texture is equal and the kind has the same parameters
/// (the shared coat is a function of them).
impl PartialEq for TexturedMaterial {
    fn eq(&self, other: &TexturedMaterial) -> bool {
        use TexturedKind::*;
        self.texture == other.texture
            && match (&self.kind, &other.kind) {
                (Diffuse, Diffuse) => true,
                (
                    CoatedDiffuse { alpha, eta, .. },
                    CoatedDiffuse {
                        alpha: a2, eta: e2, ..
                    },
                ) => alpha == a2 && eta == e2,
                _ => false,
            }
    }
}

impl TexturedMaterial {
    /// The BSDF of reflectance `r` of this kind.
    fn with_reflectance(&self, r: Rgb) -> BsdfAt<'static> {
        match &self.kind {
            TexturedKind::Diffuse => BsdfAt::Textured(Diffuse::new(r)),
            TexturedKind::CoatedDiffuse { eta, coat, .. } => {
                BsdfAt::TexturedCoated(coated_diffuse_on(Box::new(coat.clone()), r, *eta))
            }
        }
    }

    /// The constant stand-in of the material (the texture's mean; for the
    /// coat's base clamped to [0, 1]), for the scene's per-material table
    /// (`Scene::materials`).
    pub fn stand_in(&self) -> Box<dyn Bsdf> {
        let mean = self.texture.mean();
        match &self.kind {
            TexturedKind::Diffuse => Box::new(Diffuse::new(mean)),
            TexturedKind::CoatedDiffuse { eta, coat, .. } => Box::new(coated_diffuse_on(
                Box::new(coat.clone()),
                mean.clamp(Rgb::ZERO, Rgb::ONE),
                *eta,
            )),
        }
    }
}

/// The BSDF at a surface point: the material's own, or one built from the
/// texture's reflectance there.
pub enum BsdfAt<'a> {
    Shared(&'a (dyn Bsdf + 'static)),
    Textured(Diffuse),
    TexturedCoated(Sum),
}

impl std::ops::Deref for BsdfAt<'_> {
    type Target = dyn Bsdf;
    #[inline]
    fn deref(&self) -> &(dyn Bsdf + 'static) {
        match self {
            BsdfAt::Shared(b) => *b,
            BsdfAt::Textured(d) => d,
            BsdfAt::TexturedCoated(s) => s,
        }
    }
}

impl Scene {
    /// The BSDF of `material` at surface coordinates `uv` (only textured
    /// materials depend on `uv`; their reflectance is clamped to [0, 1],
    /// as pbrt-v4's materials clamp their texture's value).
    #[inline]
    pub fn bsdf(&self, material: u32, uv: Vec2) -> BsdfAt<'_> {
        match self.textures.get(material as usize) {
            Some(Some(t)) => t.with_reflectance(t.texture.lookup(uv).clamp(Rgb::ZERO, Rgb::ONE)),
            _ => BsdfAt::Shared(self.materials[material as usize].as_ref()),
        }
    }
}
