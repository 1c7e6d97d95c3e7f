//! Glossy reflection S: the normalized (energy-conserving) modified Phong
//! lobe of Lafortune & Willems, f = ρ_s (n+2)/(2π) cos^n α, α the angle
//! between wi and the mirror direction of wo.
//!
//! Two-sided (reflects on `wo`'s side); zero below the horizon and for
//! cos α ≤ 0. Sampling draws the lobe (n+1)/(2π) cos^n α about the mirror
//! direction and returns `None` for directions below the horizon, so `pdf`
//! integrates to less than one for oblique `wo` (the lost mass). The
//! directional albedo depends on θo: it is tabulated at construction over
//! cos θo by deterministic quadrature ([`phong_albedo`]) and interpolated.
use super::mirror::reflect_z;
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::sampling::{power_cosine, power_cosine_pdf, power_cosine_pdf_of};

/// Entries of the albedo table, uniform in cos θo ∈ [0, 1].
pub const ALBEDO_TABLE_SIZE: usize = 64;

#[derive(Clone, Debug)]
pub struct Phong {
    pub reflectance: Rgb,
    pub exponent: f32,
    /// a(cos θo) for ρ_s = 1 at cos θo = i/(N − 1).
    albedo_table: Vec<f32>,
}

impl Phong {
    /// Panics on a negative or non-finite exponent or reflectance.
    pub fn new(reflectance: Rgb, exponent: f32) -> Phong {
        assert!(
            exponent.is_finite() && exponent >= 0.0,
            "Phong: bad exponent {exponent}"
        );
        assert!(
            reflectance.is_finite() && reflectance.min_element() >= 0.0,
            "Phong: bad reflectance {reflectance}"
        );
        let last = (ALBEDO_TABLE_SIZE - 1) as f64;
        let albedo_table = (0..ALBEDO_TABLE_SIZE)
            .map(|i| phong_albedo(exponent as f64, i as f64 / last) as f32)
            .collect();
        Phong {
            reflectance,
            exponent,
            albedo_table,
        }
    }

    /// cos α = wi · reflect(wo) (symmetric in wo, wi), or None when the
    /// pair is not on one side of the surface.
    fn cos_alpha(wo: Vec3, wi: Vec3) -> Option<f32> {
        if wo.z * wi.z > 0.0 {
            Some(wi.dot(reflect_z(wo)).min(1.0))
        } else {
            None
        }
    }
}

/// Inner integral ∫₀^{2π} max(0, A + B cos β) dβ for A ≥ 0, B ≥ 0:
/// 2πA when A ≥ B, else 2(A β₀ + B sin β₀) with β₀ = arccos(−A/B).
fn clipped_cos_integral(a: f64, b: f64) -> f64 {
    if a >= b {
        2.0 * std::f64::consts::PI * a
    } else {
        let beta0 = (-a / b).clamp(-1.0, 1.0).acos();
        2.0 * (a * beta0 + b * beta0.sin())
    }
}

fn adaptive_simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, eps: f64) -> f64 {
    #[allow(clippy::too_many_arguments)]
    fn rec(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        eps: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * eps {
            left + right + delta / 15.0
        } else {
            rec(f, a, m, fa, flm, fm, left, 0.5 * eps, depth - 1)
                + rec(f, m, b, fm, frm, fb, right, 0.5 * eps, depth - 1)
        }
    }
    let (fa, fb, fm) = (f(a), f(b), f(0.5 * (a + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    rec(f, a, b, fa, fm, fb, whole, eps, 40)
}

/// Directional albedo of the normalized Phong lobe with ρ_s = 1,
/// a(θo) = (n+2)/(2π) ∫_{H⁺} cos^n α cos θi dωi, computed in lobe
/// coordinates (α, β) about the mirror direction: cos θi = cos α cos θo +
/// sin α sin θo cos β, the β-integral in closed form
/// (`clipped_cos_integral`), and α through v = 1 − cos^{n+1} α, which
/// turns (n+1) cos^n α sin α dα into dv: a = (n+2)/(2π(n+1)) ∫₀¹ G(α(v)) dv,
/// by adaptive Simpson split at the kink α = π/2 − θo.
pub fn phong_albedo(exponent: f64, cos_theta_o: f64) -> f64 {
    let n = exponent.max(0.0);
    let c = cos_theta_o.clamp(0.0, 1.0);
    let s = (1.0 - c * c).max(0.0).sqrt();
    let g = |v: f64| {
        let ca = (1.0 - v).max(0.0).powf(1.0 / (n + 1.0));
        let sa = (1.0 - ca * ca).max(0.0).sqrt();
        clipped_cos_integral(ca * c, sa * s)
    };
    // Kink where A = B: cos α = sin θo.
    let v_kink = 1.0 - s.powf(n + 1.0);
    let pieces = 16;
    let mut total = 0.0;
    for (lo, hi) in [(0.0, v_kink), (v_kink, 1.0)] {
        if hi <= lo {
            continue;
        }
        let h = (hi - lo) / pieces as f64;
        for k in 0..pieces {
            let a = lo + h * k as f64;
            total += adaptive_simpson(&g, a, a + h, 1e-10);
        }
    }
    ((n + 2.0) / (2.0 * std::f64::consts::PI * (n + 1.0)) * total).clamp(0.0, 1.0)
}

impl Bsdf for Phong {
    /// f = ρ_s (n+2)/(2π) cos^n α for cos α > 0 on `wo`'s side, else zero.
    fn eval(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> Rgb {
        match Self::cos_alpha(wo, wi) {
            Some(ca) if ca > 0.0 => {
                let n = self.exponent;
                self.reflectance * ((n + 2.0) * 0.5 * crate::math::INV_PI * ca.powf(n))
            }
            _ => Rgb::ZERO,
        }
    }

    /// `eval` and `pdf` sharing cos^n α (the same operations, so the same
    /// bits as the two calls).
    #[inline]
    fn eval_pdf(&self, wo: Vec3, wi: Vec3, _mode: Mode) -> (Rgb, f32) {
        match Self::cos_alpha(wo, wi) {
            Some(ca) if ca > 0.0 => {
                let n = self.exponent;
                let c = ca.powf(n);
                let f = self.reflectance * ((n + 2.0) * 0.5 * crate::math::INV_PI * c);
                (f, power_cosine_pdf_of(c, n))
            }
            // ca ≤ 0 or NaN: f = 0 and power_cosine_pdf = 0
            _ => (Rgb::ZERO, 0.0),
        }
    }

    /// (n+1)/(2π) cos^n α on `wo`'s side of the surface, else zero.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match Self::cos_alpha(wo, wi) {
            Some(ca) => power_cosine_pdf(ca, self.exponent),
            None => 0.0,
        }
    }

    fn sample(&self, wo: Vec3, _uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if wo.z == 0.0 || !wo.is_finite() {
            return None;
        }
        let r = reflect_z(wo).normalize();
        let wi = Frame::from_normal(r)
            .to_world(power_cosine(u, self.exponent))
            .normalize();
        if wi.z * wo.z <= 0.0 {
            return None; // below the horizon: the lost mass
        }
        let (f, pdf) = self.eval_pdf(wo, wi, mode);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi,
            f,
            pdf,
            delta: false,
        })
    }

    /// Tabulated a(|cos θo|)·ρ_s, linearly interpolated.
    fn albedo(&self, wo: Vec3) -> Rgb {
        let c = wo.z.abs().min(1.0);
        if !c.is_finite() {
            return Rgb::ZERO;
        }
        let x = c * (ALBEDO_TABLE_SIZE - 1) as f32;
        let i = (x as usize).min(ALBEDO_TABLE_SIZE - 2);
        let t = x - i as f32;
        let a = self.albedo_table[i] * (1.0 - t) + self.albedo_table[i + 1] * t;
        self.reflectance * a
    }
    fn is_delta(&self) -> bool {
        false
    }
    fn class_at(&self, _wo: Vec3, _wi: Vec3) -> VertexClass {
        VertexClass::G
    }
    fn name(&self) -> &'static str {
        "phong"
    }
}
