//! Isotropic microfacet distributions (Beckmann, GGX/Trowbridge-Reitz):
//! D, Smith G1/G, and sampling of (visible) normals. Roughness α is the
//! distribution's own parameter (pbrt's `remaproughness false`).
use crate::math::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    Beckmann,
    Ggx,
}

#[derive(Clone, Copy, Debug)]
pub struct Microfacet {
    pub kind: MicrofacetKind,
    pub alpha: f32,
}

impl Microfacet {
    pub fn new(kind: MicrofacetKind, alpha: f32) -> Microfacet {
        Microfacet { kind, alpha }
    }
    /// Normal distribution D(h), local frame.
    pub fn d(&self, h: Vec3) -> f32 {
        let _ = h;
        todo!("materials helper")
    }
    /// Smith masking G1(w, h).
    pub fn g1(&self, w: Vec3) -> f32 {
        let _ = w;
        todo!("materials helper")
    }
    /// Sample a microfacet normal for outgoing `wo`.
    pub fn sample_h(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let _ = (wo, u);
        todo!("materials helper")
    }
    /// Density of `h` under `sample_h(wo, ·)`.
    pub fn pdf_h(&self, wo: Vec3, h: Vec3) -> f32 {
        let _ = (wo, h);
        todo!("materials helper")
    }
}
