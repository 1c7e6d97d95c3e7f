//! The data of the report's image viewer (`assets/report/viewer.js`): the
//! reference, every estimator's mean, its per-pixel relMSE map and its
//! first run (`run0.exr`), as IEEE half floats (little endian, base64),
//! embedded in `report.html` so that the page works from disk, offline.
//!
//! Size: 2 bytes per channel, base64 adds a third, so a 512² RGB image is
//! 2.1 MB and a scalar map 0.7 MB. Images are added in the order
//! reference, means, error maps, single runs until [`BUDGET`] bytes of
//! base64 are reached; the page lists what was left out. Half floats
//! carry 11 significant bits (relative error ≤ 2⁻¹¹ ≈ 4.9·10⁻⁴); values
//! beyond ±65504 become ±∞ (shown as such by the readout).

use base64::Engine as _;
use serde::Serialize;

use super::colour::{Field, Scale};
use crate::experiment::Results;
use crate::image::Image;

/// Largest total of base64 image data in one page (bytes).
pub const BUDGET: usize = 28_000_000;

/// One image of the viewer.
#[derive(Clone, Debug, Serialize)]
pub struct ViewerImage {
    /// Stable id (`reference`, `mean:<estimator>`, `relmse:<estimator>`,
    /// `run0:<estimator>`), used by keys, buttons and the browser test.
    pub id: String,
    /// Button text.
    pub label: String,
    /// Channels per pixel: 3 (RGB radiance, tone mapped with the
    /// exposure slider) or 1 (a scalar, in log false colour).
    pub channels: u32,
    /// For scalar maps: the log colour scale [lo, hi] (the PNG chart's).
    pub log_range: Option<[f64; 2]>,
    /// Half floats, little endian, row-major from the top-left pixel,
    /// channels interleaved; base64.
    pub data: String,
}

/// Everything the viewer script reads.
#[derive(Clone, Debug, Serialize)]
pub struct ViewerData {
    pub width: u32,
    pub height: u32,
    /// Initial exposure in stops (the charts': reference mean → 0.25).
    pub stops: f32,
    pub images: Vec<ViewerImage>,
    /// Images that did not fit the budget, by id.
    pub left_out: Vec<String>,
    /// 64 samples of viridis (`colour::viridis`) for the scalar maps.
    pub viridis: Vec<[u8; 3]>,
}

/// Half floats of `values`, little endian, in base64.
pub fn encode_half(values: impl IntoIterator<Item = f32>) -> String {
    let mut bytes = Vec::new();
    for v in values {
        bytes.extend_from_slice(&half::f16::from_f32(v).to_le_bytes());
    }
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn rgb(img: &Image) -> String {
    encode_half(img.data.iter().flat_map(|p| p.iter().copied()))
}

/// An image the viewer may show: two labels and how to load it (width
/// and its encoded data).
type Candidate<'a> = (
    String,
    String,
    Box<dyn Fn() -> anyhow::Result<(u32, String)> + 'a>,
);

/// Collects the viewer's images from the store; `relmse_scale` is the
/// scale of the relMSE chart (shared by all estimators).
pub fn collect(res: &Results, stops: f32, relmse_scale: Scale) -> anyhow::Result<ViewerData> {
    let s = &res.summary;
    let mut candidates: Vec<Candidate<'_>> = Vec::new();
    candidates.push((
        "reference".into(),
        format!("reference ({} spp)", s.reference.spp),
        Box::new(|| Ok((3, rgb(&res.image("reference/mean.exr")?)))),
    ));
    for e in &s.estimators {
        let n = e.name.clone();
        candidates.push((
            format!("mean:{n}"),
            format!("{n}: mean of {}", s.runs),
            Box::new(move || Ok((3, rgb(&res.estimator_image(&n, "mean")?)))),
        ));
    }
    for e in &s.estimators {
        let n = e.name.clone();
        candidates.push((
            format!("relmse:{n}"),
            format!("{n}: relMSE map"),
            Box::new(move || {
                let f = Field::channel_mean(&res.estimator_image(&n, "relmse")?);
                Ok((1, encode_half(f.data.iter().map(|&v| v as f32))))
            }),
        ));
    }
    for e in &s.estimators {
        let n = e.name.clone();
        let path = res
            .dir
            .join("estimators")
            .join(crate::experiment::results::slug(&n))
            .join("run0.exr");
        if path.is_file() {
            candidates.push((
                format!("run0:{n}"),
                format!("{n}: run 1 ({} spp)", s.spp),
                Box::new(move || Ok((3, rgb(&res.estimator_image(&n, "run0")?)))),
            ));
        }
    }
    let log_range = match relmse_scale {
        Scale::Log { lo, hi } => Some([lo, hi]),
        _ => None,
    };
    let pixels = s.width as usize * s.height as usize;
    let mut out = ViewerData {
        width: s.width,
        height: s.height,
        stops,
        images: Vec::new(),
        left_out: Vec::new(),
        viridis: (0..64)
            .map(|k| super::colour::viridis(k as f64 / 63.0))
            .collect(),
    };
    let mut used = 0usize;
    for (id, label, load) in candidates {
        let channels = if id.starts_with("relmse:") { 1 } else { 3 };
        let size = (pixels * channels * 2).div_ceil(3) * 4;
        if used + size > BUDGET {
            out.left_out.push(id);
            continue;
        }
        let (channels, data) = load()?;
        used += data.len();
        out.images.push(ViewerImage {
            id,
            label,
            channels,
            log_range: (channels == 1).then_some(log_range).flatten(),
            data,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_round_trip() {
        let text = encode_half([1.0f32, 0.5, 65504.0, 1e6]);
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(text)
            .unwrap();
        let back: Vec<f32> = bytes
            .chunks_exact(2)
            .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect();
        assert_eq!(back[..3], [1.0, 0.5, 65504.0]);
        assert!(back[3].is_infinite());
    }
}
