//! Isotropic microfacet distributions (Beckmann, GGX/Trowbridge-Reitz):
//! D, Smith G1/G, and sampling of (visible) normals. Roughness α is the
//! distribution's own parameter (pbrt's `remaproughness false`).
//!
//! Conventions (local frame, z = macro normal, all directions unit):
//! - D(h) is normalised so that ∫ D(h) cos θh dωh = 1 over the upper
//!   hemisphere; D(h) = 0 for h.z ≤ 0.
//! - Smith masking with the distribution's exact Λ:
//!   G1(w) = 1 / (1 + Λ(w)); the joint masking-shadowing term is the
//!   **height-correlated** form G(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi))
//!   (Heitz 2014, "Understanding the masking-shadowing function").
//! - Sampling draws h from the distribution of **visible normals**
//!   D_wo(h) = G1(wo) max(0, wo·h) D(h) / cos θo (Heitz & d'Eon 2014):
//!   GGX by Heitz's 2018 hemisphere-section method ("Sampling the GGX
//!   distribution of visible normals", JCGT 7(4)); Beckmann by exact
//!   inversion of the visible-slope marginal CDF of the α = 1
//!   configuration (the approach of Heitz & d'Eon 2014 / Jakob's Mitsuba
//!   variant) with a safeguarded Newton iteration in f64, then stretching
//!   by α. `pdf_h` returns D_wo(h), exact for both.
//!
//! α is clamped to ≥ [`Microfacet::MIN_ALPHA`] so that no division by α
//! or α² can overflow; α = 0.005 is well above that limit.
use crate::math::{Vec2, Vec3, PI};
use statrs::function::erf::{erf_inv, erfc};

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

const SQRT_PI: f64 = 1.772_453_850_905_516;

impl Microfacet {
    /// Smallest roughness accepted (smaller values are clamped to it).
    pub const MIN_ALPHA: f32 = 1e-4;

    pub fn new(kind: MicrofacetKind, alpha: f32) -> Microfacet {
        let alpha = if alpha.is_finite() {
            alpha.max(Self::MIN_ALPHA)
        } else {
            1.0
        };
        Microfacet { kind, alpha }
    }

    /// Normal distribution D(h), local frame. GGX:
    /// D = 1 / (π α² ((hx² + hy²)/α² + hz²)²); Beckmann:
    /// D = exp(−tan²θh / α²) / (π α² cos⁴θh). Zero for h.z ≤ 0.
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let r2 = h.x * h.x + h.y * h.y;
        let v = match self.kind {
            MicrofacetKind::Ggx => {
                let t = r2 / a2 + h.z * h.z;
                1.0 / (PI * a2 * t * t)
            }
            MicrofacetKind::Beckmann => {
                let z2 = h.z * h.z;
                let tan2 = r2 / z2;
                (-tan2 / a2).exp() / (PI * a2 * z2 * z2)
            }
        };
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }

    /// Smith Λ(w) of the distribution (depends on w only, isotropic).
    /// GGX: Λ = (√(1 + α² tan²θ) − 1)/2; Beckmann, with a = 1/(α tanθ):
    /// Λ = (erf(a) − 1)/2 + exp(−a²)/(2 a √π). +∞ at grazing, 0 at the pole.
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z = w.z.abs() as f64;
        let r = ((w.x as f64).powi(2) + (w.y as f64).powi(2)).sqrt();
        if r == 0.0 {
            return 0.0;
        }
        if z == 0.0 {
            return f32::INFINITY;
        }
        let alpha = self.alpha as f64;
        let l = match self.kind {
            MicrofacetKind::Ggx => {
                let t = alpha * r / z; // α tan θ
                let q = t * t;
                // (√(1+q) − 1)/2 written without cancellation.
                q / (2.0 * (1.0 + (1.0 + q).sqrt()))
            }
            MicrofacetKind::Beckmann => {
                let a = z / (alpha * r);
                if a > 12.0 {
                    0.0
                } else {
                    -0.5 * erfc(a) + (-a * a).exp() / (2.0 * a * SQRT_PI)
                }
            }
        };
        l.max(0.0) as f32
    }

    /// Smith masking G1(w) = 1 / (1 + Λ(w)) (the χ⁺(w·h) factor is
    /// applied by the callers).
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated Smith masking-shadowing
    /// G(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Sample a microfacet normal for outgoing `wo` (upper hemisphere;
    /// `wo.z < 0` is treated as its mirror image through the surface)
    /// from the visible-normal distribution D_wo(h).
    pub fn sample_h(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let wo = Vec3::new(wo.x, wo.y, wo.z.abs());
        let h = match self.kind {
            MicrofacetKind::Ggx => self.sample_ggx_vndf(wo, u),
            MicrofacetKind::Beckmann => self.sample_beckmann_vndf(wo, u),
        };
        if h.is_finite() && h.z > 0.0 {
            h
        } else {
            Vec3::Z
        }
    }

    /// Density of `h` under `sample_h(wo, ·)`: the visible-normal density
    /// D_wo(h) = G1(wo) max(0, wo·h) D(h) / |cos θo| (solid angle of h).
    pub fn pdf_h(&self, wo: Vec3, h: Vec3) -> f32 {
        let wo = Vec3::new(wo.x, wo.y, wo.z.abs());
        if wo.z <= 0.0 {
            return 0.0;
        }
        let woh = wo.dot(h);
        if woh <= 0.0 {
            return 0.0;
        }
        let p = self.g1(wo) * woh * self.d(h) / wo.z;
        if p.is_finite() {
            p
        } else {
            0.0
        }
    }

    /// Heitz 2018: stretch wo to the α = 1 configuration, sample the
    /// projected hemisphere (a disk whose far half is squashed by
    /// (1 + cos θ)/2), lift to the hemisphere, unstretch.
    fn sample_ggx_vndf(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize_or(Vec3::Z);
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let (sp, cp) = (2.0 * PI * u.y).sin_cos();
        let p1 = r * cp;
        let mut p2 = r * sp;
        let s = 0.5 * (1.0 + vh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let pz = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let nh = t1 * p1 + t2 * p2 + vh * pz;
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(0.0)).normalize_or(Vec3::Z)
    }

    /// Beckmann visible normals: in the α = 1 frame with wo at polar angle
    /// θ in the xz-plane, visible slopes (x̃, ỹ) have density
    /// ∝ max(0, cot θ − x̃) e^{−x̃²} e^{−ỹ²}; ỹ is Gaussian (σ² = 1/2) and
    /// x̃ inverts the marginal CDF
    /// C(x) = cot θ (√π/2) erfc(−x) + e^{−x²}/2 (up to normalisation).
    fn sample_beckmann_vndf(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let frame = self.beckmann_frame(wo);
        frame.normal(frame.slope_x(u.x as f64), beckmann_slope_y(u.y as f64))
    }

    fn beckmann_frame(&self, wo: Vec3) -> BeckmannFrame {
        let a = self.alpha as f64;
        let (sx, sy, sz) = (a * wo.x as f64, a * wo.y as f64, wo.z.abs() as f64);
        let sr = (sx * sx + sy * sy).sqrt();
        if sr < 1e-9 * sz || sr == 0.0 {
            BeckmannFrame {
                alpha: a,
                cot: f64::INFINITY,
                cphi: 1.0,
                sphi: 0.0,
            }
        } else {
            BeckmannFrame {
                alpha: a,
                cot: sz / sr,
                cphi: sx / sr,
                sphi: sy / sr,
            }
        }
    }

    /// The normals `sample_h(wo, (ux[i], uy[j]))` for every grid point,
    /// row-major in `i` (`out[i * uy.len() + j]`). For Beckmann the slope
    /// inversion depends on one coordinate each, so this costs
    /// `ux.len() + uy.len()` inversions instead of their product.
    pub fn sample_h_grid(&self, wo: Vec3, ux: &[f32], uy: &[f32], out: &mut Vec<Vec3>) {
        out.clear();
        let wo = Vec3::new(wo.x, wo.y, wo.z.abs());
        match self.kind {
            MicrofacetKind::Ggx => {
                for &x in ux {
                    out.extend(uy.iter().map(|&y| self.sample_h(wo, Vec2::new(x, y))));
                }
            }
            MicrofacetKind::Beckmann => {
                let frame = self.beckmann_frame(wo);
                let ys: Vec<f64> = uy.iter().map(|&y| beckmann_slope_y(y as f64)).collect();
                for &x in ux {
                    let xs = frame.slope_x(x as f64);
                    out.extend(ys.iter().map(|&y| {
                        let h = frame.normal(xs, y);
                        if h.is_finite() && h.z > 0.0 {
                            h
                        } else {
                            Vec3::Z
                        }
                    }));
                }
            }
        }
    }
}

/// wo's stretched configuration for Beckmann visible-slope sampling.
struct BeckmannFrame {
    alpha: f64,
    /// cot θ of the stretched wo (+∞ at normal incidence).
    cot: f64,
    cphi: f64,
    sphi: f64,
}

impl BeckmannFrame {
    /// x̃ of the α = 1 configuration from u ∈ [0, 1).
    fn slope_x(&self, u: f64) -> f64 {
        let u = u.clamp(1e-9, 1.0 - 1e-9);
        if self.cot.is_finite() {
            beckmann_visible_slope(self.cot, u)
        } else {
            erf_inv(2.0 * u - 1.0)
        }
    }

    /// Rotate the slope (x̃, ỹ) to wo's azimuth, unstretch by α, and turn
    /// the slope into the normal (−x, −y, 1)/‖·‖.
    fn normal(&self, xs: f64, ys: f64) -> Vec3 {
        let mx = self.alpha * (self.cphi * xs - self.sphi * ys);
        let my = self.alpha * (self.sphi * xs + self.cphi * ys);
        let n = (mx * mx + my * my + 1.0).sqrt();
        Vec3::new((-mx / n) as f32, (-my / n) as f32, (1.0 / n) as f32)
    }
}

/// ỹ of the α = 1 configuration: Gaussian with variance ½.
fn beckmann_slope_y(u: f64) -> f64 {
    erf_inv(2.0 * u.clamp(1e-9, 1.0 - 1e-9) - 1.0)
}

/// Solve C(x) = u·C(c) for x ∈ (−∞, c], with
/// C(x) = c (√π/2) erfc(−x) + e^{−x²}/2 and C′(x) = (c − x) e^{−x²}:
/// Newton steps, falling back to bisection whenever a step leaves the
/// bracket.
fn beckmann_visible_slope(c: f64, u: f64) -> f64 {
    let cdf = |x: f64| c * 0.5 * SQRT_PI * erfc(-x) + 0.5 * (-x * x).exp();
    let target = u * cdf(c);
    let (mut lo, mut hi) = (-9.0f64, c);
    if hi <= lo {
        return hi;
    }
    // Start from the Gaussian (normal-incidence) quantile.
    let mut x = erf_inv(2.0 * u - 1.0).clamp(lo, hi);
    for _ in 0..64 {
        let g = cdf(x) - target;
        if g > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let dg = (c - x) * (-x * x).exp();
        let mut next = x - g / dg;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - x).abs() < 1e-10 * (1.0 + x.abs()) || hi - lo < 1e-12 {
            return next;
        }
        x = next;
    }
    x
}
