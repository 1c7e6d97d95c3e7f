//! Image difference metrics of two images of the same size, a test image
//! A and a reference B (what `mislab compare` reports, as pbrt-v4's
//! `imgtool diff` / `imgtool error` do):
//!
//! - MSE = (1/3N) Σ_pixels Σ_channels (A − B)²;
//! - relMSE = (1/3N) Σ (A − B)² / (B² + ε), ε stated by the caller (the
//!   experiments' default is 0.01, `Spec::epsilon`);
//! - MAE = (1/3N) Σ |A − B|;
//! - FLIP (`flip`): NVIDIA's perceptual difference, LDR-FLIP of the two
//!   images tone-mapped for display.
//!
//! All sums are accumulated in f64; per channel and overall (the overall
//! figure is the mean of the three channels).

pub mod flip;

use anyhow::{bail, Result};
use serde::Serialize;

use crate::image::Image;

/// Per-channel (R, G, B) and overall values of one metric.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ChannelMetric {
    pub rgb: [f64; 3],
    /// Mean of the three channels.
    pub all: f64,
}

impl ChannelMetric {
    fn from_sums(s: [f64; 3], n: usize) -> ChannelMetric {
        let rgb = s.map(|v| v / n as f64);
        ChannelMetric {
            rgb,
            all: (rgb[0] + rgb[1] + rgb[2]) / 3.0,
        }
    }
}

/// MSE, relMSE and MAE of A against the reference B.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ErrorMetrics {
    pub mse: ChannelMetric,
    pub rel_mse: ChannelMetric,
    /// The ε of relMSE.
    pub epsilon: f64,
    pub mae: ChannelMetric,
}

/// Fails unless `a` and `b` have the same, non-zero size.
pub fn check_same_size(a: &Image, b: &Image) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) || a.data.is_empty() {
        bail!(
            "images must have the same non-zero size, got {}x{} and {}x{}",
            a.width,
            a.height,
            b.width,
            b.height
        );
    }
    Ok(())
}

/// MSE, relMSE (with `epsilon` > 0) and MAE of `a` against the reference `b`.
pub fn error_metrics(a: &Image, b: &Image, epsilon: f64) -> Result<ErrorMetrics> {
    check_same_size(a, b)?;
    if !(epsilon > 0.0 && epsilon.is_finite()) {
        bail!("the ε of relMSE must be a positive number, got {epsilon}");
    }
    let (mut se, mut rel, mut ae) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    for (pa, pb) in a.data.iter().zip(&b.data) {
        for c in 0..3 {
            let (x, y) = (pa[c] as f64, pb[c] as f64);
            let d = x - y;
            se[c] += d * d;
            rel[c] += d * d / (y * y + epsilon);
            ae[c] += d.abs();
        }
    }
    let n = a.data.len();
    Ok(ErrorMetrics {
        mse: ChannelMetric::from_sums(se, n),
        rel_mse: ChannelMetric::from_sums(rel, n),
        epsilon,
        mae: ChannelMetric::from_sums(ae, n),
    })
}

/// The difference image A − B, per pixel and channel (signed, linear).
pub fn difference(a: &Image, b: &Image) -> Result<Image> {
    check_same_size(a, b)?;
    let mut out = Image::new(a.width, a.height);
    for ((o, pa), pb) in out.data.iter_mut().zip(&a.data).zip(&b.data) {
        *o = [pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]];
    }
    Ok(out)
}

/// A w × h image with every pixel `v` (for the tests of both modules).
#[cfg(test)]
pub(crate) fn constant(w: u32, h: u32, v: [f32; 3]) -> Image {
    let mut img = Image::new(w, h);
    img.data.fill(v);
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_constant_images_are_the_closed_forms() {
        let a = constant(8, 4, [1.0, 0.5, 0.25]);
        let b = constant(8, 4, [0.5, 0.5, 1.0]);
        let m = error_metrics(&a, &b, 0.01).unwrap();
        assert_eq!(m.mse.rgb, [0.25, 0.0, 0.5625]);
        assert!((m.mse.all - 0.8125 / 3.0).abs() < 1e-15);
        assert_eq!(m.mae.rgb, [0.5, 0.0, 0.75]);
        let rel = [0.25 / (0.25 + 0.01), 0.0, 0.5625 / (1.0 + 0.01)];
        for c in 0..3 {
            assert!((m.rel_mse.rgb[c] - rel[c]).abs() < 1e-15, "{c}");
        }
        assert_eq!(m.epsilon, 0.01);
        // identical images: all zero
        let z = error_metrics(&a, &a, 0.01).unwrap();
        assert_eq!((z.mse.all, z.rel_mse.all, z.mae.all), (0.0, 0.0, 0.0));
        // the difference image
        assert_eq!(difference(&a, &b).unwrap().get(3, 2), [0.5, 0.0, -0.75]);
    }

    #[test]
    fn sizes_and_epsilon_are_checked() {
        let a = constant(8, 4, [1.0; 3]);
        assert!(error_metrics(&a, &constant(4, 4, [1.0; 3]), 0.01).is_err());
        assert!(error_metrics(&a, &a, 0.0).is_err());
        assert!(error_metrics(&a, &a, f64::NAN).is_err());
        assert!(difference(&a, &constant(8, 5, [1.0; 3])).is_err());
    }
}
