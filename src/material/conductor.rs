//! Rough conductor: microfacet BRDF (Beckmann or GGX) with the conductor
//! Fresnel term from complex index eta + i k per RGB channel.
//!
//! f(wo, wi) = D(h) G(wo, wi) F(wo·h) / (4 |cos θo| |cos θi|), h the
//! half vector, G the height-correlated Smith term (see `microfacet`).
//! Two-sided: for `wo.z < 0` both directions are mirrored through the
//! surface (z → −z) first. Sampling: h from the visible normals of `wo`,
//! wi = reflect(wo, h), pdf = D_wo(h) / (4 |wo·h|). The directional albedo
//! ∫ f |cos θi| dωi is tabulated at construction over √|cos θo| and
//! linearly interpolated.
use super::{Bsdf, BsdfSample, Microfacet, MicrofacetKind, Mode, VertexClass};
use crate::math::{Rgb, Vec2, Vec3};
use glam::DVec3;

/// Entries of the albedo table, at |cos θo| = (i / (N − 1))² (denser
/// towards grazing, where narrow lobes change fastest).
pub const ALBEDO_TABLE_SIZE: usize = 48;
/// Strata of the albedo estimate of each table entry (u.x × u.y).
pub const ALBEDO_STRATA: (usize, usize) = (32, 32);
/// |cos θo| used for the table's first node (the limit at grazing).
const ALBEDO_MIN_COS: f32 = 1e-4;

#[derive(Debug)]
pub struct Conductor {
    pub distribution: Microfacet,
    pub eta: Rgb,
    pub k: Rgb,
    albedo_table: Vec<Rgb>,
}

impl Conductor {
    /// Builds the conductor and its tabulated directional albedo.
    pub fn new(distribution: Microfacet, eta: Rgb, k: Rgb) -> Conductor {
        let mut c = Conductor {
            distribution,
            eta,
            k,
            albedo_table: Vec::new(),
        };
        c.albedo_table = (0..ALBEDO_TABLE_SIZE)
            .map(|i| {
                let t = i as f32 / (ALBEDO_TABLE_SIZE - 1) as f32;
                c.albedo_estimate(
                    (t * t).max(ALBEDO_MIN_COS),
                    ALBEDO_STRATA.0,
                    ALBEDO_STRATA.1,
                )
            })
            .collect();
        c
    }

    /// Fresnel reflectance F(cos θ) of this conductor, per channel.
    pub fn fresnel(&self, cos_theta: f32) -> Rgb {
        fresnel_conductor(cos_theta, self.eta, self.k)
    }

    /// Deterministic stratified importance-sampled estimate of the albedo
    /// at cos θo = `mu`: h from the visible normals of wo, for which
    /// ∫ f cos θi dωi = E[F(wo·h) G(wo, wi) / G1(wo)] (zero when wi falls
    /// below the horizon), by the midpoint rule on `nx × ny` unequal
    /// strata of the sample square, finer where u maps to the lobe's tails
    /// (where wi crosses the horizon): towards u.x → 1 for GGX, towards
    /// both ends of both axes for Beckmann. Each midpoint is weighted by
    /// its stratum's area, so the rule is exact for constant integrands.
    pub fn albedo_estimate(&self, mu: f32, nx: usize, ny: usize) -> Rgb {
        let mu = mu.clamp(1e-6, 1.0);
        let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
        let md = &self.distribution;
        let (bx, by) = match md.kind {
            MicrofacetKind::Ggx => (strata_bounds(nx, 3, false), strata_bounds(ny, 1, false)),
            MicrofacetKind::Beckmann => (strata_bounds(nx, 2, true), strata_bounds(ny, 2, true)),
        };
        let mid = |b: &[f64]| -> Vec<f32> {
            b.windows(2).map(|w| (0.5 * (w[0] + w[1])) as f32).collect()
        };
        let mut hs = Vec::with_capacity(nx * ny);
        md.sample_h_grid(wo, &mid(&bx), &mid(&by), &mut hs);
        let g1o = md.g1(wo);
        let mut sum = DVec3::ZERO;
        for (i, x) in bx.windows(2).enumerate() {
            for (j, y) in by.windows(2).enumerate() {
                let h = hs[i * ny + j];
                let woh = wo.dot(h);
                if woh <= 0.0 {
                    continue;
                }
                let wi = 2.0 * woh * h - wo;
                if wi.z <= 0.0 {
                    continue;
                }
                let w = md.g(wo, wi) / g1o;
                if w.is_finite() {
                    let area = (x[1] - x[0]) * (y[1] - y[0]);
                    sum += (self.fresnel(woh) * w).as_dvec3() * area;
                }
            }
        }
        sum.as_vec3()
    }

    /// f in the upper-hemisphere configuration (wo.z > 0, wi.z > 0).
    fn eval_up(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let h = (wo + wi).normalize_or_zero();
        if h.z <= 0.0 {
            return Rgb::ZERO;
        }
        let woh = wo.dot(h);
        if woh <= 0.0 {
            return Rgb::ZERO;
        }
        let md = &self.distribution;
        let s = md.d(h) * md.g(wo, wi) / (4.0 * wo.z * wi.z);
        let f = self.fresnel(woh) * s;
        if s.is_finite() && f.is_finite() {
            f
        } else {
            Rgb::ZERO
        }
    }
}

/// Boundaries 0 = b_0 < … < b_n = 1 of `n` strata of [0, 1]: uniform in
/// v = i/n, mapped by u = 1 − (1 − v)^p (finer near 1 for p > 1) or, if
/// `symmetric`, by its mirror-symmetric version about ½ (finer near 0
/// and 1).
fn strata_bounds(n: usize, p: i32, symmetric: bool) -> Vec<f64> {
    (0..=n)
        .map(|i| {
            let v = i as f64 / n as f64;
            if symmetric {
                let t = 2.0 * v - 1.0;
                0.5 * (1.0 + t.signum() * (1.0 - (1.0 - t.abs()).powi(p)))
            } else {
                1.0 - (1.0 - v).powi(p)
            }
        })
        .collect()
}

/// Mirror a direction through the surface plane (z → −z).
#[inline]
fn flip(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

/// Unpolarised Fresnel reflectance of a conductor with complex relative
/// index η = n + i k, exact (Born & Wolf): with cos θt = √(1 − sin²θ/η²),
/// r⊥ = (cos θ − η cos θt)/(cos θ + η cos θt),
/// r∥ = (η cos θ − cos θt)/(η cos θ + cos θt), F = (|r⊥|² + |r∥|²)/2.
/// Evaluated in f64 per channel; `cos_theta` is clamped to [0, 1].
pub fn fresnel_conductor(cos_theta: f32, eta: Rgb, k: Rgb) -> Rgb {
    let f = |n: f32, kk: f32| fresnel_complex(cos_theta as f64, n as f64, kk as f64) as f32;
    Rgb::new(f(eta.x, k.x), f(eta.y, k.y), f(eta.z, k.z))
}

fn fresnel_complex(cos_theta: f64, n: f64, k: f64) -> f64 {
    let c = if cos_theta.is_finite() {
        cos_theta.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let eta = C64(n, k);
    if eta.norm2() < 1e-24 {
        return 1.0;
    }
    let sin2 = C64(1.0 - c * c, 0.0);
    let cos_t = (C64(1.0, 0.0) - sin2 / (eta * eta)).sqrt();
    let ci = C64(c, 0.0);
    let rs = (ci - eta * cos_t) / (ci + eta * cos_t);
    let rp = (eta * ci - cos_t) / (eta * ci + cos_t);
    let r = 0.5 * (rs.norm2() + rp.norm2());
    if r.is_finite() {
        r.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Minimal complex number for the Fresnel term.
#[derive(Clone, Copy, Debug)]
struct C64(f64, f64);

impl C64 {
    fn norm2(self) -> f64 {
        self.0 * self.0 + self.1 * self.1
    }
    /// Principal square root (non-negative real part).
    fn sqrt(self) -> C64 {
        let m = self.norm2().sqrt();
        let re = (0.5 * (m + self.0)).max(0.0).sqrt();
        let im = (0.5 * (m - self.0)).max(0.0).sqrt();
        C64(re, if self.1 < 0.0 { -im } else { im })
    }
}

impl std::ops::Add for C64 {
    type Output = C64;
    fn add(self, o: C64) -> C64 {
        C64(self.0 + o.0, self.1 + o.1)
    }
}

impl std::ops::Sub for C64 {
    type Output = C64;
    fn sub(self, o: C64) -> C64 {
        C64(self.0 - o.0, self.1 - o.1)
    }
}

impl std::ops::Mul for C64 {
    type Output = C64;
    fn mul(self, o: C64) -> C64 {
        C64(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
}

impl std::ops::Div for C64 {
    type Output = C64;
    fn div(self, o: C64) -> C64 {
        let d = o.norm2();
        C64(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
}

impl Bsdf for Conductor {
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        if wo.z == 0.0 || wo.z * wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        if wo.z < 0.0 {
            self.eval_up(flip(wo), flip(wi))
        } else {
            self.eval_up(wo, wi)
        }
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z == 0.0 || wo.z * wi.z <= 0.0 {
            return 0.0;
        }
        let (wo, wi) = if wo.z < 0.0 {
            (flip(wo), flip(wi))
        } else {
            (wo, wi)
        };
        let h = (wo + wi).normalize_or_zero();
        let woh = wo.dot(h);
        if h.z <= 0.0 || woh <= 0.0 {
            return 0.0;
        }
        let p = self.distribution.pdf_h(wo, h) / (4.0 * woh);
        if p.is_finite() {
            p
        } else {
            0.0
        }
    }

    fn sample(&self, wo: Vec3, _uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let below = wo.z < 0.0;
        let wo_up = if below { flip(wo) } else { wo };
        let h = self.distribution.sample_h(wo_up, u);
        let woh = wo_up.dot(h);
        if woh <= 0.0 {
            return None;
        }
        let wi_up = (2.0 * woh * h - wo_up).normalize_or_zero();
        if wi_up.z <= 0.0 {
            return None;
        }
        let wi = if below { flip(wi_up) } else { wi_up };
        // f and pdf of the returned direction, by the same code as
        // eval/pdf (exact consistency).
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let f = self.eval(wo, wi, mode);
        Some(BsdfSample {
            wi,
            f,
            pdf,
            delta: false,
        })
    }

    fn albedo(&self, wo: Vec3) -> Rgb {
        let mu = wo.z.abs();
        if !mu.is_finite() || self.albedo_table.is_empty() {
            return Rgb::ZERO;
        }
        let x = mu.min(1.0).sqrt() * (ALBEDO_TABLE_SIZE - 1) as f32;
        let i = (x as usize).min(ALBEDO_TABLE_SIZE - 2);
        let t = x - i as f32;
        self.albedo_table[i] * (1.0 - t) + self.albedo_table[i + 1] * t
    }

    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::G
    }

    fn name(&self) -> &'static str {
        "conductor"
    }
}
