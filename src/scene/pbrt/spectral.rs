//! A spectral material parameter (pbrt-v4's `spectrum eta`, `spectrum k`)
//! → one linear-sRGB triple: mislab renders in RGB, so a spectrum is
//! projected once at load time and the light transport then runs per RGB
//! channel. This is an RGB approximation of spectral transport, not the
//! same thing (README, pbrt-v4 section).
//!
//! The projection of a spectrum f(λ) onto channel c ∈ {R, G, B} is
//!
//!   f_c = ∫ f(λ) w_c(λ) dλ / ∫ w_c(λ) dλ,
//!   w_c(λ) = D65(λ) · (M · (x̄, ȳ, z̄)(λ))_c,
//!
//! i.e. the CIE 1931 XYZ of f under the D65 illuminant, converted to
//! linear sRGB by the IEC 61966-2-1 matrix M, with each channel divided by
//! the same integral of the constant spectrum 1. So a constant spectrum c
//! maps exactly to (c, c, c) (tested), and for a reflectance this is its
//! sRGB colour under sRGB's own white, D65 (the usual convention; Mitsuba 3's
//! RGB variants pre-integrate a wavelength–value spectrum against the
//! CIE 1931 curves with D65 for non-emitters, the same idea). Without the
//! per-channel division the three integrals differ by the fit's error
//! (< 1 %, tested).
//!
//! - x̄, ȳ, z̄: the multi-lobe piecewise-Gaussian fit of Wyman, Sloan and
//!   Shirley, "Simple Analytic Approximations to the CIE XYZ Color
//!   Matching Functions", JCGT 2(2), 2013 (their eq. 2–4; tested against
//!   tabulated CIE 1931 values).
//! - D65: the CIE table in [`super::named_spectra::CIE_D65`] (5 nm,
//!   linearly interpolated).
//! - The integral: midpoint sums at 1 nm over 360–830 nm (the CIE 1931
//!   range). A table is evaluated piecewise-linearly between its samples
//!   and held constant beyond its ends (some glass tables start at
//!   370–380 nm, where the weights are < 0.1 % of their peak).
//!
//! Where it differs from spectral transport: a product of spectra (a path
//! bouncing on two metals) projects differently from the product of the
//! projections, and a nonlinear function of η and k (the Fresnel term)
//! of the projected η, k differs from the projection of the spectral
//! Fresnel term: at normal incidence by up to 0.03 for Au, Ag, Cu, Al
//! (`tests/it/pbrt_spectra.rs`). A dielectric's η becomes one number, the
//! ȳ-weighted mean [`luminance_mean`]; its dispersion is dropped.

use std::sync::OnceLock;

use super::named_spectra::CIE_D65;
use crate::math::Rgb;

/// The integration range (nm) and step.
pub const LAMBDA_MIN: f64 = 360.0;
pub const LAMBDA_MAX: f64 = 830.0;
const STEPS: usize = 470;

/// CIE XYZ → linear sRGB (IEC 61966-2-1, D65 white).
pub const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.2404542, -1.5371385, -0.4985314],
    [-0.9692660, 1.8760108, 0.0415560],
    [0.0556434, -0.2040259, 1.0572252],
];

/// The piecewise Gaussian g(λ; μ, σ₁, σ₂) of Wyman et al.: σ₁ below μ,
/// σ₂ above.
fn g(l: f64, mu: f64, s1: f64, s2: f64) -> f64 {
    let t = (l - mu) / if l < mu { s1 } else { s2 };
    (-0.5 * t * t).exp()
}

/// The CIE 1931 2° colour matching functions (x̄, ȳ, z̄) at λ nm, by the
/// multi-lobe fit of Wyman, Sloan and Shirley (2013).
pub fn cie_1931(l: f64) -> [f64; 3] {
    [
        1.056 * g(l, 599.8, 37.9, 31.0) + 0.362 * g(l, 442.0, 16.0, 26.7)
            - 0.065 * g(l, 501.1, 20.4, 26.2),
        0.821 * g(l, 568.8, 46.9, 40.5) + 0.286 * g(l, 530.9, 16.3, 31.1),
        1.217 * g(l, 437.0, 11.8, 36.0) + 0.681 * g(l, 459.0, 26.0, 13.8),
    ]
}

/// D65 at λ nm (linear between the 5 nm samples, clamped to 360–830).
pub fn d65(l: f64) -> f64 {
    let x = ((l - 360.0) / 5.0).clamp(0.0, (CIE_D65.len() - 1) as f64);
    let i = (x as usize).min(CIE_D65.len() - 2);
    let t = x - i as f64;
    CIE_D65[i] as f64 * (1.0 - t) + CIE_D65[i + 1] as f64 * t
}

/// A table of interleaved (λ, value) pairs (λ increasing) at λ:
/// piecewise linear, constant beyond the ends.
pub fn eval(table: &[f32], l: f64) -> f64 {
    let n = table.len() / 2;
    let lam = |i: usize| table[2 * i] as f64;
    let val = |i: usize| table[2 * i + 1] as f64;
    if n == 0 {
        return 0.0;
    }
    if l <= lam(0) {
        return val(0);
    }
    if l >= lam(n - 1) {
        return val(n - 1);
    }
    // first sample above l (exists: l < lam(n - 1))
    let j = (1..n).find(|&j| lam(j) > l).unwrap_or(n - 1);
    let t = (l - lam(j - 1)) / (lam(j) - lam(j - 1));
    val(j - 1) * (1.0 - t) + val(j) * t
}

/// The quadrature: wavelengths, the normalised channel weights w_c and the
/// normalised D65·ȳ weight, computed once.
struct Weights {
    lambda: Vec<f64>,
    rgb: Vec<[f64; 3]>,
    y: Vec<f64>,
    /// ∫ w_c / ∫ D65 ȳ before normalisation, per channel (1 for exact CMFs).
    channel_norm: [f64; 3],
}

fn weights() -> &'static Weights {
    static W: OnceLock<Weights> = OnceLock::new();
    W.get_or_init(|| {
        let h = (LAMBDA_MAX - LAMBDA_MIN) / STEPS as f64;
        let lambda: Vec<f64> = (0..STEPS)
            .map(|i| LAMBDA_MIN + (i as f64 + 0.5) * h)
            .collect();
        let mut rgb: Vec<[f64; 3]> = Vec::with_capacity(STEPS);
        let mut y: Vec<f64> = Vec::with_capacity(STEPS);
        for &l in &lambda {
            let xyz = cie_1931(l);
            let s = d65(l);
            let m = |c: usize| (0..3).map(|j| XYZ_TO_SRGB[c][j] * xyz[j]).sum::<f64>();
            rgb.push([s * m(0), s * m(1), s * m(2)]);
            y.push(s * xyz[1]);
        }
        let sum_y: f64 = y.iter().sum();
        let mut channel_norm = [0.0; 3];
        for (c, norm) in channel_norm.iter_mut().enumerate() {
            let sum: f64 = rgb.iter().map(|w| w[c]).sum();
            *norm = sum / sum_y;
            rgb.iter_mut().for_each(|w| w[c] /= sum);
        }
        y.iter_mut().for_each(|v| *v /= sum_y);
        Weights {
            lambda,
            rgb,
            y,
            channel_norm,
        }
    })
}

/// The linear-sRGB projection (f_R, f_G, f_B) of the spectrum `f` (λ in nm).
pub fn to_linear_srgb(f: impl Fn(f64) -> f64) -> [f64; 3] {
    let w = weights();
    let mut out = [0.0; 3];
    for (l, wc) in w.lambda.iter().zip(&w.rgb) {
        let v = f(*l);
        for c in 0..3 {
            out[c] += wc[c] * v;
        }
    }
    out
}

/// [`to_linear_srgb`] of a (λ, value) table, as mislab's `Rgb`.
pub fn table_to_rgb(table: &[f32]) -> Rgb {
    let [r, g, b] = to_linear_srgb(|l| eval(table, l));
    Rgb::new(r as f32, g as f32, b as f32)
}

/// The luminance-weighted mean ∫ f D65 ȳ dλ / ∫ D65 ȳ dλ: the one number
/// a dielectric's η spectrum becomes.
pub fn luminance_mean(f: impl Fn(f64) -> f64) -> f64 {
    let w = weights();
    w.lambda.iter().zip(&w.y).map(|(l, y)| y * f(*l)).sum()
}

/// ∫ w_c / ∫ D65 ȳ per channel before the normalisation: how far the
/// fitted curves' D65 white is from (1, 1, 1) in linear sRGB.
pub fn white_error() -> [f64; 3] {
    weights().channel_norm
}

/// Whether a table is constant (no dispersion to drop).
pub fn is_constant(table: &[f32]) -> bool {
    table.iter().skip(1).step_by(2).all(|v| *v == table[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_spectrum_maps_to_that_constant() {
        for c in [0.0, 0.2, 1.0, 1.5, 7.0] {
            let rgb = to_linear_srgb(|_| c);
            for v in rgb {
                assert!((v - c).abs() <= 1e-12 * c.max(1.0), "{c}: {rgb:?}");
            }
            assert!((luminance_mean(|_| c) - c).abs() <= 1e-12 * c.max(1.0));
            let t = [400.0, c as f32, 700.0, c as f32];
            assert!(is_constant(&t));
            let r = table_to_rgb(&t);
            assert!((r - Rgb::splat(c as f32)).abs().max_element() <= 1e-6 * c.max(1.0) as f32);
        }
        // a non-constant one does not (control): a ramp is blue-low, red-high
        let ramp = to_linear_srgb(|l| (l - 360.0) / 470.0);
        assert!(ramp[0] > ramp[1] && ramp[1] > ramp[2], "{ramp:?}");
        assert!(!is_constant(&[400.0, 1.0, 700.0, 2.0]));
    }

    #[test]
    fn the_fit_is_close_to_the_cie_1931_tables() {
        // CIE 1931 2° observer, 5 nm table values (CIE 15:2004), as data.
        let cie: [(f64, [f64; 3]); 6] = [
            (450.0, [0.33620, 0.03800, 1.77211]),
            (500.0, [0.00490, 0.32300, 0.27200]),
            (555.0, [0.51205, 1.00000, 0.00575]),
            (600.0, [1.06220, 0.63100, 0.00080]),
            (650.0, [0.28350, 0.10700, 0.00000]),
            (420.0, [0.13438, 0.00400, 0.64560]),
        ];
        for (l, want) in cie {
            let got = cie_1931(l);
            for c in 0..3 {
                // the fit's stated accuracy: within a few % of each peak
                assert!(
                    (got[c] - want[c]).abs() < 0.04,
                    "{l} nm, {c}: {got:?} vs {want:?}"
                );
            }
        }
        // D65 in sRGB is white to within the fit's error before normalising
        for v in white_error() {
            assert!((v - 1.0).abs() < 0.01, "{:?}", white_error());
        }
    }

    #[test]
    fn tables_are_evaluated_piecewise_linearly_and_held_at_the_ends() {
        let t = [400.0, 1.0, 500.0, 3.0, 600.0, 2.0];
        assert_eq!(eval(&t, 300.0), 1.0);
        assert_eq!(eval(&t, 450.0), 2.0);
        assert_eq!(eval(&t, 500.0), 3.0);
        assert_eq!(eval(&t, 575.0), 2.25);
        assert_eq!(eval(&t, 900.0), 2.0);
        assert!((d65(560.0) - 100.0).abs() < 1e-9);
        assert!((d65(562.5) - 0.5 * (100.0 + CIE_D65[41] as f64)).abs() < 1e-6);
    }
}
