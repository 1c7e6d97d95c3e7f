//! Colour maps, tone mapping and resampling for the image sheets.
//!
//! - [`viridis`]: a perceptually ordered sequential map (matplotlib's
//!   viridis from `colorous`), for weights and for log-scaled
//!   variances/errors; values above a clipped scale get [`OVER`].
//! - [`diverging`]: blue–white–red for signed quantities (bias / s.e.).
//! - [`tonemap_stops`]: the exposure that maps the reference mean's
//!   luminance to [`KEY`]; thumbnails are then `image::tonemap_srgb8`.

use crate::image::Image;

/// Linear value the reference image's mean luminance is exposed to.
pub const KEY: f64 = 0.25;

/// Colour of pixels without a value (no contribution, undefined ratio).
pub const NO_DATA: [u8; 3] = [150, 150, 150];

/// Colour of values above the top of a clipped log scale (the colour
/// bar shows it as an overflow box on top).
pub const OVER: [u8; 3] = [215, 25, 28];

/// Stripe colour of hatched pixels (e.g. where the CLT guard left the
/// t statistic out, so the colour underneath is not evidence of bias).
pub const HATCH: [u8; 3] = [110, 110, 110];

/// Sequential map for t ∈ [0, 1] (clamped; NaN as 0): matplotlib's
/// viridis, dark purple → teal → yellow (`colorous::VIRIDIS`, the exact
/// 256-entry map, interpolated).
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    colorous::VIRIDIS.eval_continuous(t).into_array()
}

/// Diverging map for t ∈ [−1, 1] (clamped): blue (−1) → white (0) → red
/// (+1), ColorBrewer's RdBu (`colorous::RED_BLUE`, which runs red → blue).
pub fn diverging(t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    colorous::RED_BLUE
        .eval_continuous((1.0 - t) / 2.0)
        .into_array()
}

/// Rec. 709 luminance Y = 0.2126 R + 0.7152 G + 0.0722 B.
pub fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Exposure in stops such that 2^stops · Y(reference mean) = `KEY`
/// (0 when the reference is black or not finite).
pub fn tonemap_stops(reference_mean: [f64; 3]) -> f32 {
    let y = luminance(reference_mean);
    if y.is_finite() && y > 0.0 {
        (KEY / y).log2() as f32
    } else {
        0.0
    }
}

/// Thumbnail size for an image of `w × h` aiming at `target` pixels of
/// width: an integer upscale of small images (crisp pixels), an integer
/// box downscale of large ones.
pub fn thumb_size(w: u32, h: u32, target: u32) -> (u32, u32) {
    let (w, h) = (w.max(1), h.max(1));
    if w <= target {
        let k = (target / w).max(1);
        (w * k, h * k)
    } else {
        let d = w.div_ceil(target);
        ((w / d).max(1), (h / d).max(1))
    }
}

/// A scalar per-pixel field with its resolution (NaN = no data).
#[derive(Clone, Debug)]
pub struct Field {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f64>,
}

impl Field {
    /// The mean over channels of every pixel.
    pub fn channel_mean(img: &Image) -> Field {
        Field {
            width: img.width,
            height: img.height,
            data: img
                .data
                .iter()
                .map(|p| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0)
                .collect(),
        }
    }
    /// Pixelwise `f(a, b)` of two fields of one size.
    pub fn zip(&self, other: &Field, f: impl Fn(f64, f64) -> f64) -> Field {
        Field {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }
}

/// Resamples RGB8 pixels `src` (w × h) to (tw, th): nearest neighbour
/// (exact for integer upscales, a subsample for downscales of tone-mapped
/// bytes, which are never averaged in sRGB).
pub fn resample_rgb8(src: &[u8], w: u32, h: u32, tw: u32, th: u32) -> Vec<u8> {
    let mut out = Vec::with_capacity((tw * th * 3) as usize);
    for y in 0..th {
        let sy = ((y as u64 * h as u64) / th as u64) as u32;
        for x in 0..tw {
            let sx = ((x as u64 * w as u64) / tw as u64) as u32;
            let i = ((sy * w + sx) * 3) as usize;
            out.extend_from_slice(&src[i..i + 3]);
        }
    }
    out
}

/// A tone-mapped thumbnail of `img` of size `thumb_size(w, h, target)`.
pub fn thumbnail(img: &Image, stops: f32, target: u32) -> (u32, u32, Vec<u8>) {
    let (tw, th) = thumb_size(img.width, img.height, target);
    let small = if tw < img.width {
        // box-filtered, so that the thumbnail shows averages, not a
        // subsample, of the pixels
        let d = img.width.div_ceil(target);
        img.box_downsample(d, d)
    } else {
        img.clone()
    };
    let rgb = crate::image::tonemap_srgb8(&small, stops);
    (
        tw,
        th,
        resample_rgb8(&rgb, small.width, small.height, tw, th),
    )
}

/// How a scalar field becomes colour.
#[derive(Clone, Copy, Debug)]
pub enum Scale {
    /// viridis over [lo, hi].
    Linear { lo: f64, hi: f64 },
    /// viridis over [log10 lo, log10 hi]; values ≤ 0 are NO_DATA.
    Log { lo: f64, hi: f64 },
    /// diverging over [−m, m].
    Signed { m: f64 },
}

impl Scale {
    /// Position in the colour bar, 0..1 (NaN when the value has no colour).
    pub fn t(&self, v: f64) -> f64 {
        if !v.is_finite() {
            return f64::NAN;
        }
        match *self {
            Scale::Linear { lo, hi } => (v - lo) / (hi - lo).max(1e-300),
            Scale::Log { lo, hi } => {
                if v <= 0.0 {
                    f64::NAN
                } else {
                    (v.log10() - lo.log10()) / (hi.log10() - lo.log10()).max(1e-12)
                }
            }
            Scale::Signed { m } => (v / m.max(1e-300) + 1.0) / 2.0,
        }
    }
    /// The colour at bar position t ∈ [0, 1].
    pub fn colour_at(&self, t: f64) -> [u8; 3] {
        if !t.is_finite() {
            return NO_DATA;
        }
        match self {
            Scale::Signed { .. } => diverging(2.0 * t - 1.0),
            _ => viridis(t),
        }
    }
    /// The colour of value `v`; on a log scale a value above `hi` is
    /// [`OVER`] (not the top colour, so clipping is visible).
    pub fn colour(&self, v: f64) -> [u8; 3] {
        let t = self.t(v);
        if matches!(self, Scale::Log { .. }) && t > 1.0 + 1e-9 {
            return OVER;
        }
        self.colour_at(t)
    }
}

/// A false-colour thumbnail of a scalar field.
pub fn false_colour(f: &Field, scale: Scale, target: u32) -> (u32, u32, Vec<u8>) {
    let (tw, th) = thumb_size(f.width, f.height, target);
    let mut rgb = Vec::with_capacity(f.data.len() * 3);
    for &v in &f.data {
        rgb.extend_from_slice(&scale.colour(v));
    }
    (tw, th, resample_rgb8(&rgb, f.width, f.height, tw, th))
}

/// Hatches a thumbnail `rgb` (tw × th) of a `w × h` field: where
/// `masked(pixel index)` holds, every other diagonal stripe (4 px wide)
/// becomes [`HATCH`].
pub fn hatch(
    rgb: &mut [u8],
    (tw, th): (u32, u32),
    (w, h): (u32, u32),
    masked: impl Fn(usize) -> bool,
) {
    for y in 0..th {
        let sy = ((y as u64 * h as u64) / th as u64) as u32;
        for x in 0..tw {
            let sx = ((x as u64 * w as u64) / tw as u64) as u32;
            if (x + y) % 8 < 3 && masked((sy * w + sx) as usize) {
                let i = ((y * tw + x) * 3) as usize;
                rgb[i..i + 3].copy_from_slice(&HATCH);
            }
        }
    }
}

/// The `q`-quantile (0..1) of the finite values (None if there are none).
pub fn quantile(values: impl IntoIterator<Item = f64>, q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let k = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    Some(v[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_and_sizes() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(f64::NAN), [68, 1, 84]);
        let white = diverging(0.0);
        assert!(white.iter().all(|&c| c > 230), "{white:?}");
        let blue = diverging(-5.0);
        assert!(blue[2] > blue[0], "{blue:?}");
        assert_eq!(thumb_size(64, 48, 192), (192, 144));
        assert_eq!(thumb_size(640, 360, 192), (160, 90));
        assert!((tonemap_stops([0.25, 0.25, 0.25])).abs() < 1e-6);
        let s = Scale::Log { lo: 1e-3, hi: 1e1 };
        assert!((s.t(1e-1) - 0.5).abs() < 1e-12);
        assert_eq!(s.colour(0.0), NO_DATA);
        assert_eq!(quantile([3.0, 1.0, 2.0, f64::NAN], 0.5), Some(2.0));
    }
}
