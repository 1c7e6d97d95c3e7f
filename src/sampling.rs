//! Warps from the unit square to the domains the renderer samples, each
//! with its density. All densities are with respect to the natural measure
//! of the target domain (solid angle for directions, area for points).
//!
//! Inputs `u` are expected in [0, 1)². The warps avoid producing directions
//! on the boundary of their support where the density vanishes (e.g. the
//! horizon of the Phong lobe for u = 0) by using 1 − u where that matters.

use crate::math::{spherical_direction, Vec2, Vec3, INV_PI, PI};

const INV_2PI: f32 = 0.5 * INV_PI;
const INV_4PI: f32 = 0.25 * INV_PI;

/// Cosine-weighted direction on the hemisphere around +z; density cos θ/π
/// (Malley's method: a uniform disk point lifted to the hemisphere).
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density cos θ/π of [`cosine_hemisphere`]; zero for cos θ ≤ 0.
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    if cos_theta > 0.0 {
        cos_theta * INV_PI
    } else {
        0.0
    }
}

/// Uniform direction on the hemisphere around +z; density 1/(2π)
/// (cos θ = 1 − u₀ uniform in (0, 1], φ = 2π u₁).
pub fn uniform_hemisphere(u: Vec2) -> Vec3 {
    spherical_direction(1.0 - u.x, 2.0 * PI * u.y)
}

/// Density 1/(2π) of [`uniform_hemisphere`] (on the upper hemisphere).
pub fn uniform_hemisphere_pdf() -> f32 {
    INV_2PI
}

/// Uniform direction on the unit sphere; density 1/(4π)
/// (Archimedes: cos θ = 1 − 2u₀ uniform in (−1, 1]).
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    spherical_direction(1.0 - 2.0 * u.x, 2.0 * PI * u.y)
}

/// Density 1/(4π) of [`uniform_sphere`].
pub fn uniform_sphere_pdf() -> f32 {
    INV_4PI
}

/// Uniform direction in the cone around +z with cos θ ≥ `cos_max`;
/// density 1/(2π(1 − cos_max)) (cos θ uniform in [cos_max, 1]).
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let cos_max = cos_max.clamp(-1.0, 1.0);
    let cos_theta = 1.0 - u.x * (1.0 - cos_max);
    spherical_direction(cos_theta, 2.0 * PI * u.y)
}

/// Density 1/(2π(1 − cos_max)) of [`uniform_cone`]. A degenerate cone
/// (cos_max ≥ 1) has no solid-angle density: returns 0 rather than ∞.
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    let cos_max = cos_max.clamp(-1.0, 1.0);
    let solid_angle = 2.0 * PI * (1.0 - cos_max);
    if solid_angle > 0.0 {
        1.0 / solid_angle
    } else {
        0.0
    }
}

/// Direction around +z with density (n+1)/(2π) cos^n θ (the Phong lobe),
/// by inverting its θ-marginal: cos θ = (1 − u₀)^{1/(n+1)}, φ = 2π u₁.
pub fn power_cosine(u: Vec2, exponent: f32) -> Vec3 {
    let n = exponent.max(0.0);
    let cos_theta = (1.0 - u.x).powf(1.0 / (n + 1.0)).min(1.0);
    spherical_direction(cos_theta, 2.0 * PI * u.y)
}

/// Density (n+1)/(2π) cos^n θ of [`power_cosine`]; zero for cos θ ≤ 0.
pub fn power_cosine_pdf(cos_theta: f32, exponent: f32) -> f32 {
    if cos_theta > 0.0 {
        let n = exponent.max(0.0);
        power_cosine_pdf_of(cos_theta.min(1.0).powf(n), n)
    } else {
        0.0
    }
}

/// [`power_cosine_pdf`] from cos^n θ already at hand (cos θ ∈ (0, 1],
/// n ≥ 0): (n+1)/(2π) · `cos_n`.
#[inline]
pub fn power_cosine_pdf_of(cos_n: f32, exponent: f32) -> f32 {
    (exponent + 1.0) * INV_2PI * cos_n
}

/// Uniform point on the unit disk (Shirley–Chiu concentric map); density 1/π.
/// The square [−1,1]² is split into four triangular sectors by its
/// diagonals; each concentric square of half-width r maps to the circle of
/// radius r, preserving area fractions.
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let a = 2.0 * u.x - 1.0;
    let b = 2.0 * u.y - 1.0;
    if a == 0.0 && b == 0.0 {
        return Vec2::ZERO;
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, 0.25 * PI * (b / a))
    } else {
        (b, 0.5 * PI - 0.25 * PI * (a / b))
    };
    let (s, c) = phi.sin_cos();
    Vec2::new(r * c, r * s)
}

/// Uniform barycentrics (b0, b1) on a triangle (b2 = 1 − b0 − b1); density
/// 1/area on the triangle: b0 = 1 − √u₀, b1 = u₁ √u₀.
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let s = u.x.max(0.0).sqrt();
    let b0 = 1.0 - s;
    let b1 = u.y * s;
    (b0, b1)
}

/// A discrete distribution over `n` weights (an emitter's power, a lobe's
/// albedo): sampling by inverting the CDF.
///
/// `cdf[k]` is the normalised cumulative weight Σ_{i≤k} w_i / Σw (the last
/// non-zero entry and everything after it are exactly 1). `pmf(k)` is the
/// CDF step `cdf[k] − cdf[k−1]`, which is exactly the probability with which
/// `sample` returns k for u uniform in [0, 1). A zero total falls back to the
/// uniform distribution (so sampling still yields a valid index).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    pub cdf: Vec<f32>,
    pub total: f32,
}

impl Distribution1D {
    /// Panics on negative or non-finite weights; `total` may be zero.
    pub fn new(weights: &[f32]) -> Distribution1D {
        for (k, &w) in weights.iter().enumerate() {
            assert!(
                w.is_finite() && w >= 0.0,
                "Distribution1D: weight {k} is {w}"
            );
        }
        let n = weights.len();
        let total64: f64 = weights.iter().map(|&w| w as f64).sum();
        let mut cdf = Vec::with_capacity(n);
        if total64 > 0.0 {
            let mut acc = 0.0f64;
            for &w in weights {
                acc += w as f64;
                cdf.push((acc / total64) as f32);
            }
            let last = weights.iter().rposition(|&w| w > 0.0).unwrap_or(0);
            for c in &mut cdf[last..] {
                *c = 1.0;
            }
        } else {
            for k in 0..n {
                cdf.push((k + 1) as f32 / n as f32);
            }
            if let Some(c) = cdf.last_mut() {
                *c = 1.0;
            }
        }
        Distribution1D {
            cdf,
            total: total64 as f32,
        }
    }

    /// Index with probability w_k / Σw and that probability. Panics when
    /// the distribution is empty.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        assert!(
            !self.cdf.is_empty(),
            "Distribution1D::sample on an empty distribution"
        );
        // First k with cdf[k] > u; zero-weight entries are never returned.
        let k = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.cdf.len() - 1);
        (k, self.pmf(k))
    }

    /// Probability of index `k` (zero outside the range).
    pub fn pmf(&self, k: usize) -> f32 {
        if k >= self.cdf.len() {
            return 0.0;
        }
        let lo = if k == 0 { 0.0 } else { self.cdf[k - 1] };
        (self.cdf[k] - lo).max(0.0)
    }

    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distribution_skips_zero_weights() {
        let d = Distribution1D::new(&[0.0, 1.0, 0.0, 3.0, 0.0]);
        assert_eq!(d.total, 4.0);
        assert_eq!(d.sample(0.0).0, 1);
        assert_eq!(d.sample(0.2499).0, 1);
        assert_eq!(d.sample(0.25).0, 3);
        assert_eq!(d.sample(0.99999994).0, 3);
        assert!((d.pmf(1) - 0.25).abs() < 1e-7 && (d.pmf(3) - 0.75).abs() < 1e-7);
        assert_eq!(d.pmf(0) + d.pmf(2) + d.pmf(4), 0.0);
        let z = Distribution1D::new(&[0.0, 0.0]);
        assert_eq!(z.pmf(0), 0.5);
        assert_eq!(z.sample(0.7).0, 1);
    }

    #[test]
    fn concentric_disk_maps_corners_and_centre() {
        assert_eq!(concentric_disk(Vec2::splat(0.5)), Vec2::ZERO);
        let p = concentric_disk(Vec2::new(1.0, 0.5));
        assert!((p - Vec2::X).length() < 1e-6);
        for u in [Vec2::ZERO, Vec2::new(0.9, 0.1), Vec2::new(0.3, 0.99)] {
            assert!(concentric_disk(u).length() <= 1.0 + 1e-6);
        }
    }
}
