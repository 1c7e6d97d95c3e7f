//! The tone-mapped 8-bit sRGB PNG preview of an image: exposure, clamp,
//! the sRGB transfer function, non-finite pixels in magenta.

use std::fs;
use std::path::Path;

use anyhow::{anyhow, Result};

use super::{check_shape, write_atomically, Image};

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) of a linear
/// value in [0, 1]: 12.92·v for v ≤ 0.0031308, else 1.055·v^(1/2.4) − 0.055.
pub fn srgb_oetf(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Tone maps to 8-bit sRGB, row-major RGB bytes: each channel is scaled by
/// the exposure 2^stops, clamped to [0, 1], passed through [`srgb_oetf`]
/// and rounded to the nearest of 0..=255. Non-finite pixels become magenta.
pub fn tonemap_srgb8(img: &Image, stops: f32) -> Vec<u8> {
    let scale = 2f32.powf(stops);
    let mut out = Vec::with_capacity(img.data.len() * 3);
    for p in &img.data {
        if !p.iter().all(|c| c.is_finite()) {
            out.extend_from_slice(&[255, 0, 255]);
            continue;
        }
        for &c in p {
            let v = (c * scale).clamp(0.0, 1.0);
            let v = if v.is_finite() { v } else { 1.0 }; // huge c × scale
            out.push((srgb_oetf(v) * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

/// Writes an 8-bit sRGB PNG preview: exposure `2^stops`, clamp, sRGB OETF
/// (see [`tonemap_srgb8`]), atomically.
pub fn write_png_preview(path: &Path, img: &Image, stops: f32) -> Result<()> {
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    check_shape(img)?;
    let rgb = tonemap_srgb8(img, stops);
    write_atomically(path, |tmp| {
        let mut backend = BitMapBackend::new(tmp, (img.width, img.height));
        backend
            .blit_bitmap((0, 0), (img.width, img.height), &rgb)
            .map_err(|e| anyhow!("{e}"))?;
        backend
            .present()
            .map_err(|e| anyhow!("PNG encoding failed: {e}"))?;
        drop(backend);
        fs::File::open(tmp)?.sync_all()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::{leftovers, pattern, scratch_dir};
    use super::*;

    #[test]
    fn srgb_oetf_known_values() {
        assert_eq!(srgb_oetf(0.0), 0.0);
        assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_oetf(0.0031308) - 0.040449936).abs() < 1e-6);
        assert!((srgb_oetf(0.18) - 0.46135613).abs() < 1e-5);
        let img = Image {
            width: 3,
            height: 1,
            data: vec![[0.5, 0.0, 2.0], [0.09, -1.0, 1e30], [0.125; 3]],
        };
        // 0.5·2^1 = 1 → 255; 0.09·2 = 0.18 → round(0.46136·255) = 118;
        // 0.125·2 = 0.25 → round(0.53714·255) = 137.
        assert_eq!(
            tonemap_srgb8(&img, 1.0),
            vec![255, 0, 255, 118, 0, 255, 137, 137, 137]
        );
    }

    /// CRC-32 (ISO 3309, polynomial 0xEDB88320), bitwise, for checking PNG
    /// chunks.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn png_preview_has_the_expected_size_and_valid_chunks() {
        let dir = scratch_dir("png");
        let path = dir.join("p.png");
        write_png_preview(&path, &pattern(37, 23), 0.0).unwrap();
        let b = fs::read(&path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
        let (mut at, mut kinds) = (8usize, Vec::new());
        while at < b.len() {
            let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
            let body = &b[at + 4..at + 8 + len];
            let crc = u32::from_be_bytes(b[at + 8 + len..at + 12 + len].try_into().unwrap());
            assert_eq!(crc32(body), crc, "bad CRC in chunk {:?}", &body[..4]);
            kinds.push(String::from_utf8_lossy(&body[..4]).into_owned());
            if &body[..4] == b"IHDR" {
                let d = &body[4..];
                assert_eq!(u32::from_be_bytes(d[0..4].try_into().unwrap()), 37);
                assert_eq!(u32::from_be_bytes(d[4..8].try_into().unwrap()), 23);
                assert_eq!((d[8], d[9]), (8, 2), "8-bit RGB");
            }
            at += 12 + len;
        }
        assert_eq!(kinds.first().map(String::as_str), Some("IHDR"));
        assert_eq!(kinds.last().map(String::as_str), Some("IEND"));
        assert!(kinds.iter().any(|k| k == "IDAT"));
        assert!(leftovers(&dir, &["p.png"]).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }
}
