//! Image textures for a diffuse `reflectance` (pbrt-v4's `imagemap`
//! spectrum texture): texels decoded to linear RGB, looked up at a surface
//! point's (u, v) by bilinear interpolation.
//!
//! Conventions (pbrt-v4's `ImageTexture`, so that a file renders as in
//! pbrt): the texture coordinates are st = (su·u + du, sv·v + dv) (the
//! `uv` mapping with `uscale`, `vscale`, `udelta`, `vdelta`); t is flipped,
//! t ← 1 − t, so that v = 0 is the image's bottom row; the lookup point in
//! texel space is (s·W − ½, t·H − ½) and the four texels around it are
//! blended bilinearly (as lerps: a constant texture is exact), outside the image wrapped by `wrap` (`repeat`,
//! `clamp`, `black`). The value is × `scale`, and 1 − value with
//! `invert`.
//!
//! Decoding: EXR through `image::read_exr` (linear), PNG through the `png`
//! crate (8 or 16 bits, grey, grey + alpha, RGB, RGBA or palette), TGA by
//! [`decode_tga`] here (uncompressed or RLE, true-colour 24/32-bit or grey
//! 8-bit: the Bitterli scenes' textures; a few lines, so no crate); alpha
//! is dropped. 8/16-bit values are decoded with `encoding`: "sRGB" (the
//! sRGB transfer curve inverted), "linear" or "gamma g" (value^g);
//! pbrt-v4's default is sRGB for PNG and linear for every other format.

use std::path::Path;

use anyhow::{bail, Context, Result};

use crate::math::{Rgb, Vec2};

/// How a lookup outside [0, 1)² is wrapped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wrap {
    Repeat,
    Clamp,
    Black,
}

/// How 8/16-bit PNG values map to linear values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoding {
    Linear,
    Srgb,
    Gamma(f32),
}

impl Encoding {
    /// pbrt-v4's `encoding` string: "linear", "sRGB", "gamma g".
    pub fn parse(s: &str) -> Option<Encoding> {
        match s {
            "linear" => Some(Encoding::Linear),
            "sRGB" | "srgb" => Some(Encoding::Srgb),
            _ => s
                .strip_prefix("gamma ")
                .and_then(|g| g.trim().parse::<f32>().ok())
                .filter(|g| *g > 0.0 && g.is_finite())
                .map(Encoding::Gamma),
        }
    }
    /// The linear value of an encoded value `v` ∈ [0, 1].
    pub fn to_linear(self, v: f32) -> f32 {
        match self {
            Encoding::Linear => v,
            // The inverse of the sRGB transfer curve (IEC 61966-2-1).
            Encoding::Srgb if v <= 0.04045 => v / 12.92,
            Encoding::Srgb => ((v + 0.055) / 1.055).powf(2.4),
            Encoding::Gamma(g) => v.powf(g),
        }
    }
}

/// The (u, v) → st mapping: st = (su·u + du, sv·v + dv).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvMapping {
    pub su: f32,
    pub sv: f32,
    pub du: f32,
    pub dv: f32,
}

impl Default for UvMapping {
    fn default() -> Self {
        UvMapping {
            su: 1.0,
            sv: 1.0,
            du: 0.0,
            dv: 0.0,
        }
    }
}

/// A linear-RGB image texture with its lookup parameters.
#[derive(Clone, PartialEq)]
pub struct ImageTexture {
    /// Where it came from (for messages and listings).
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 at the top of the image file.
    pub texels: Vec<Rgb>,
    pub wrap: Wrap,
    pub mapping: UvMapping,
    pub scale: f32,
    pub invert: bool,
}

impl std::fmt::Debug for ImageTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ImageTexture({}, {}x{})",
            self.name, self.width, self.height
        )
    }
}

impl ImageTexture {
    /// A texture of `width × height` linear texels (row 0 at the top), with
    /// pbrt-v4's default parameters (repeat, identity mapping, scale 1).
    pub fn new(name: &str, width: u32, height: u32, texels: Vec<Rgb>) -> Result<ImageTexture> {
        if width == 0 || height == 0 || texels.len() != width as usize * height as usize {
            bail!(
                "texture {name}: {} texels for {width}x{height}",
                texels.len()
            );
        }
        if texels.iter().any(|t| !t.is_finite()) {
            bail!("texture {name}: non-finite texel values");
        }
        Ok(ImageTexture {
            name: name.to_string(),
            width,
            height,
            texels,
            wrap: Wrap::Repeat,
            mapping: UvMapping::default(),
            scale: 1.0,
            invert: false,
        })
    }

    /// Reads an EXR (linear) or a PNG (decoded with `encoding`).
    pub fn read(path: &Path, encoding: Encoding) -> Result<ImageTexture> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let name = path.display().to_string();
        match ext.as_str() {
            "exr" => {
                let img = crate::image::read_exr(path)?;
                let texels = img.data.iter().map(|p| Rgb::from_array(*p)).collect();
                ImageTexture::new(&name, img.width, img.height, texels)
            }
            "png" => {
                let (w, h, texels) = read_png(path, encoding)
                    .with_context(|| format!("cannot read PNG texture {name}"))?;
                ImageTexture::new(&name, w, h, texels)
            }
            "tga" => {
                let bytes = std::fs::read(path)
                    .with_context(|| format!("cannot read TGA texture {name}"))?;
                let (w, h, texels) = decode_tga(&bytes, encoding)
                    .with_context(|| format!("malformed TGA texture {name}"))?;
                ImageTexture::new(&name, w, h, texels)
            }
            _ => bail!("texture {name}: only .png, .tga and .exr image textures are supported"),
        }
    }

    /// The mean texel value (after scale and invert): a stand-in for
    /// listings.
    pub fn mean(&self) -> Rgb {
        let sum: Rgb = self.texels.iter().copied().sum();
        self.finish(sum / self.texels.len() as f32)
    }

    fn finish(&self, v: Rgb) -> Rgb {
        let v = v * self.scale;
        if self.invert {
            (Rgb::ONE - v).max(Rgb::ZERO)
        } else {
            v
        }
    }

    /// Texel (x, y) with the wrap mode applied (x, y may be outside).
    fn texel(&self, x: i64, y: i64) -> Rgb {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = match self.wrap {
            Wrap::Repeat => (x.rem_euclid(w), y.rem_euclid(h)),
            Wrap::Clamp => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
            Wrap::Black => {
                if x < 0 || y < 0 || x >= w || y >= h {
                    return Rgb::ZERO;
                }
                (x, y)
            }
        };
        self.texels[(y * w + x) as usize]
    }

    /// The texture's value at surface coordinates `uv` (module doc).
    pub fn lookup(&self, uv: Vec2) -> Rgb {
        let m = &self.mapping;
        let s = m.su * uv.x + m.du;
        let t = 1.0 - (m.sv * uv.y + m.dv);
        let x = s * self.width as f32 - 0.5;
        let y = t * self.height as f32 - 0.5;
        if !(x.is_finite() && y.is_finite()) {
            return Rgb::ZERO;
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        // Bilinear as two lerps, a + (b − a)·f: the same value as the
        // weighted sum of four texels, and exact where they are equal (a
        // constant texture returns its value bit for bit).
        let lerp = |a: Rgb, b: Rgb, f: f32| a + (b - a) * f;
        let top = lerp(self.texel(xi, yi), self.texel(xi + 1, yi), fx);
        let bottom = lerp(self.texel(xi, yi + 1), self.texel(xi + 1, yi + 1), fx);
        let v = lerp(top, bottom, fy);
        self.finish(v)
    }
}

/// Decodes a PNG to linear RGB texels (row 0 at the top).
fn read_png(path: &Path, encoding: Encoding) -> Result<(u32, u32, Vec<Rgb>)> {
    let file = std::fs::File::open(path)?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    // Palette → RGB, bit depths < 8 → 8; 16 bits are kept.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info()?;
    let info = reader.info();
    let (w, h) = (info.width, info.height);
    if w as u64 * h as u64 > 1 << 28 {
        bail!("{w}x{h} pixels is more than mislab reads");
    }
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf)?;
    let bytes = &buf[..frame.buffer_size()];
    let channels = match frame.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => bail!("palette image not expanded"),
    };
    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let value = |i: usize| -> f32 {
        let v = if sixteen {
            u16::from_be_bytes([bytes[2 * i], bytes[2 * i + 1]]) as f32 / 65535.0
        } else {
            bytes[i] as f32 / 255.0
        };
        encoding.to_linear(v)
    };
    let mut texels = Vec::with_capacity(w as usize * h as usize);
    for px in 0..w as usize * h as usize {
        let base = px * channels;
        texels.push(if channels < 3 {
            Rgb::splat(value(base))
        } else {
            Rgb::new(value(base), value(base + 1), value(base + 2))
        });
    }
    Ok((w, h, texels))
}

/// Decodes a TGA image (types 2 and 10: true-colour, 24 or 32 bits, BGR(A);
/// types 3 and 11: grey, 8 bits; 10 and 11 run-length encoded; either
/// vertical origin) to texels with row 0 at the top.
pub fn decode_tga(b: &[u8], encoding: Encoding) -> Result<(u32, u32, Vec<Rgb>)> {
    if b.len() < 18 {
        bail!("shorter than a TGA header");
    }
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as usize;
    let (id_len, cmap_type, ty) = (b[0] as usize, b[1], b[2]);
    let (w, h, depth, desc) = (u16_at(12), u16_at(14), b[16] as usize, b[17]);
    let grey = matches!(ty, 3 | 11);
    let rle = matches!(ty, 10 | 11);
    if !matches!(ty, 2 | 3 | 10 | 11) || cmap_type != 0 {
        bail!("TGA image type {ty} (colour map {cmap_type}) is not supported (true-colour or grey only)");
    }
    let bpp = depth / 8;
    if !(grey && depth == 8 || !grey && (depth == 24 || depth == 32)) {
        bail!("TGA depth {depth} bits for image type {ty} is not supported");
    }
    if w == 0 || h == 0 {
        bail!("TGA of {w}x{h} pixels");
    }
    let n = w * h;
    let mut pixels = Vec::with_capacity(n * bpp);
    let mut pos = 18 + id_len;
    let data = |pos: usize, len: usize| {
        b.get(pos..pos + len)
            .ok_or_else(|| anyhow::anyhow!("TGA data ends early at byte {pos}"))
    };
    if rle {
        while pixels.len() < n * bpp {
            let head = *data(pos, 1)?.first().unwrap() as usize;
            pos += 1;
            let count = (head & 0x7f) + 1;
            if head & 0x80 != 0 {
                let px = data(pos, bpp)?;
                for _ in 0..count {
                    pixels.extend_from_slice(px);
                }
                pos += bpp;
            } else {
                pixels.extend_from_slice(data(pos, count * bpp)?);
                pos += count * bpp;
            }
        }
        pixels.truncate(n * bpp);
    } else {
        pixels.extend_from_slice(data(pos, n * bpp)?);
    }
    let top_origin = desc & 0x20 != 0;
    let right_to_left = desc & 0x10 != 0;
    let v = |x: u8| encoding.to_linear(x as f32 / 255.0);
    let mut texels = vec![Rgb::ZERO; n];
    for (k, px) in pixels.chunks_exact(bpp).enumerate() {
        let (x, y) = (k % w, k / w);
        let x = if right_to_left { w - 1 - x } else { x };
        let y = if top_origin { y } else { h - 1 - y };
        texels[y * w + x] = if grey {
            Rgb::splat(v(px[0]))
        } else {
            Rgb::new(v(px[2]), v(px[1]), v(px[0]))
        };
    }
    Ok((w as u32, h as u32, texels))
}
