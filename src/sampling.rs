//! Warps from the unit square to the domains the renderer samples, each
//! with its density. All densities are with respect to the natural measure
//! of the target domain (solid angle for directions, area for points).

use crate::math::{Vec2, Vec3};

/// Cosine-weighted direction on the hemisphere around +z; density cos θ/π.
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let _ = u;
    todo!("sampling helper")
}
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    let _ = cos_theta;
    todo!("sampling helper")
}

/// Uniform direction on the hemisphere around +z; density 1/(2π).
pub fn uniform_hemisphere(u: Vec2) -> Vec3 {
    let _ = u;
    todo!("sampling helper")
}
pub fn uniform_hemisphere_pdf() -> f32 {
    todo!("sampling helper")
}

/// Uniform direction on the unit sphere; density 1/(4π).
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let _ = u;
    todo!("sampling helper")
}
pub fn uniform_sphere_pdf() -> f32 {
    todo!("sampling helper")
}

/// Uniform direction in the cone around +z with cos θ ≥ `cos_max`;
/// density 1/(2π(1 − cos_max)).
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let _ = (u, cos_max);
    todo!("sampling helper")
}
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    let _ = cos_max;
    todo!("sampling helper")
}

/// Direction around +z with density (n+1)/(2π) cos^n θ (the Phong lobe).
pub fn power_cosine(u: Vec2, exponent: f32) -> Vec3 {
    let _ = (u, exponent);
    todo!("sampling helper")
}
pub fn power_cosine_pdf(cos_theta: f32, exponent: f32) -> f32 {
    let _ = (cos_theta, exponent);
    todo!("sampling helper")
}

/// Uniform point on the unit disk (Shirley–Chiu concentric map); density 1/π.
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let _ = u;
    todo!("sampling helper")
}

/// Uniform barycentrics (b0, b1) on a triangle (b2 = 1 − b0 − b1); density
/// 1/area on the triangle.
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let _ = u;
    todo!("sampling helper")
}

/// A discrete distribution over `n` weights (an emitter's power, a lobe's
/// albedo): sampling by inverting the CDF.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    pub cdf: Vec<f32>,
    pub total: f32,
}

impl Distribution1D {
    /// Panics on negative or non-finite weights; `total` may be zero.
    pub fn new(weights: &[f32]) -> Distribution1D {
        let _ = weights;
        todo!("sampling helper")
    }
    /// Index with probability w_k / Σw and that probability.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let _ = u;
        todo!("sampling helper")
    }
    /// Probability of index `k`.
    pub fn pmf(&self, k: usize) -> f32 {
        let _ = k;
        todo!("sampling helper")
    }
    pub fn len(&self) -> usize {
        self.cdf.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }
}
