//! Images and their files: linear float RGB OpenEXR (the measurement) and
//! a tone-mapped 8-bit sRGB PNG preview.

use std::path::Path;

use anyhow::Result;

/// A linear RGB image, row-major, (0,0) top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub data: Vec<[f32; 3]>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            data: vec![[0.0; 3]; width as usize * height as usize],
        }
    }
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.data[(y * self.width + x) as usize]
    }
    /// Mean over all pixels, per channel, in f64.
    pub fn mean(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for p in &self.data {
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
        let n = self.data.len().max(1) as f64;
        [s[0] / n, s[1] / n, s[2] / n]
    }
}

/// Writes linear float RGB OpenEXR (32-bit float channels R, G, B),
/// atomically (temporary file + rename).
pub fn write_exr(path: &Path, img: &Image) -> Result<()> {
    let _ = (path, img);
    todo!("cli helper")
}

/// Reads the RGB channels of an OpenEXR file as linear float.
pub fn read_exr(path: &Path) -> Result<Image> {
    let _ = path;
    todo!("cli helper")
}

/// Writes an 8-bit sRGB PNG preview: exposure `2^stops`, clamp, sRGB OETF.
pub fn write_png_preview(path: &Path, img: &Image, stops: f32) -> Result<()> {
    let _ = (path, img, stops);
    todo!("cli helper")
}
