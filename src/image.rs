//! Images and their files: linear float RGB OpenEXR (the measurement) and
//! a tone-mapped 8-bit sRGB PNG preview.
//!
//! Every file is written atomically: the bytes go to a temporary file in
//! the destination's directory, which is then renamed over the destination,
//! so a crash or an error never leaves a half-written image behind.
//!
//! Non-finite pixels: [`write_exr`] refuses to write an image containing
//! NaN or ±Inf and returns an error naming how many there are and where the
//! first one is (an EXR is a measurement; a NaN in it must be noticed, not
//! averaged into an experiment). [`write_png_preview`] is only a preview:
//! it writes non-finite pixels as magenta (255, 0, 255) so they are visible.
//!
//! The PNG encoder is the one already in the dependency tree through
//! plotters' `bitmap_encoder` feature (plotters → image → png); no PNG
//! crate is added for it.

use std::fs;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{anyhow, bail, Context, Result};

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
    /// Number of pixels with at least one NaN or infinite channel.
    pub fn count_nonfinite(&self) -> usize {
        self.data
            .iter()
            .filter(|p| !p.iter().all(|c| c.is_finite()))
            .count()
    }
    /// (x, y) of the first non-finite pixel in row-major order, if any.
    pub fn first_nonfinite(&self) -> Option<(u32, u32)> {
        let w = self.width.max(1) as usize;
        let i = self
            .data
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))?;
        Some(((i % w) as u32, (i / w) as u32))
    }

    /// Box-downsamples by integer factors (fx, fy) ≥ 1 to
    /// (max(1, W/fx), max(1, H/fy)): output pixel (x, y) is the mean of
    /// the input pixels [fx·x, fx·x + fx) × [fy·y, fy·y + fy) that exist,
    /// accumulated in f64. Columns and rows that do not fill a box at the
    /// right and bottom are left out (none when fx | W and fy | H).
    pub fn box_downsample(&self, fx: u32, fy: u32) -> Image {
        let (fx, fy) = (fx.max(1), fy.max(1));
        let (w, h) = ((self.width / fx).max(1), (self.height / fy).max(1));
        let mut out = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut s = [0.0f64; 3];
                let mut n = 0.0f64;
                for yy in y * fy..((y + 1) * fy).min(self.height) {
                    for xx in x * fx..((x + 1) * fx).min(self.width) {
                        let p = self.get(xx, yy);
                        for c in 0..3 {
                            s[c] += p[c] as f64;
                        }
                        n += 1.0;
                    }
                }
                let n = n.max(1.0);
                out.data[(y * w + x) as usize] = s.map(|v| (v / n) as f32);
            }
        }
        out
    }
}

/// Checks that `data` has `width × height` pixels and that both are > 0.
fn check_shape(img: &Image) -> Result<()> {
    if img.width == 0 || img.height == 0 {
        bail!("image has an empty resolution {}x{}", img.width, img.height);
    }
    let n = img.width as usize * img.height as usize;
    if img.data.len() != n {
        bail!(
            "image buffer holds {} pixels but {}x{} needs {n}",
            img.data.len(),
            img.width,
            img.height
        );
    }
    Ok(())
}

/// The temporary sibling of `path` used for an atomic write:
/// `.<file name>.<pid>.<counter>.tmp.<ext>` in the same directory (same
/// file system, so the final rename is atomic). The original extension is
/// kept last because some encoders pick the format from it.
fn temp_sibling(path: &Path) -> Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| anyhow!("output path {} has no file name", path.display()))?
        .to_string_lossy();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(".{name}.{}.{n}.tmp.{ext}", std::process::id());
    Ok(path.with_file_name(tmp))
}

/// Runs `write(tmp)` on a temporary sibling of `path`, then renames it to
/// `path`. On any error the temporary file is removed and `path` is left
/// as it was (absent or the previous version).
fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_sibling(path)?;
    let result = write(&tmp).and_then(|()| {
        fs::rename(&tmp, path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
    });
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename).
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, |tmp| {
        let mut f =
            fs::File::create(tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })
}

/// Encodes `img` as an OpenEXR file in memory: one layer, channels R, G, B
/// as 32-bit float, lossless ZIP compression.
pub fn encode_exr(img: &Image) -> Result<Vec<u8>> {
    use exr::prelude::{
        Encoding, Image as ExrImage, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage,
    };
    check_shape(img)?;
    let w = img.width as usize;
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let [r, g, b] = img.data[p.y() * w + p.x()];
        (r, g, b)
    });
    let layer = Layer::new(
        (w, img.height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut buf = Cursor::new(Vec::new());
    ExrImage::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut buf)
        .map_err(|e| anyhow!("EXR encoding failed: {e}"))?;
    Ok(buf.into_inner())
}

/// Writes linear float RGB OpenEXR (32-bit float channels R, G, B),
/// atomically (temporary file + rename).
///
/// Refuses (returns an error, writes nothing) if any pixel is NaN or
/// infinite; see the module documentation.
pub fn write_exr(path: &Path, img: &Image) -> Result<()> {
    check_shape(img)?;
    let bad = img.count_nonfinite();
    if bad > 0 {
        let (x, y) = img.first_nonfinite().unwrap_or((0, 0));
        bail!(
            "refusing to write {}: {bad} of {} pixels are NaN or infinite (first at x={x}, y={y})",
            path.display(),
            img.data.len()
        );
    }
    let bytes = encode_exr(img)?;
    write_bytes_atomically(path, &bytes)
}

/// Largest pixel count mislab renders or reads (8192²), also the limit of
/// `settings`.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Reads the RGB channels of an OpenEXR file as linear float.
///
/// Takes the first layer that has channels named exactly R, G and B (any
/// sample type, converted to f32), at its largest resolution level; other
/// channels are ignored. So pbrt-v4's outputs read directly: the `rgb`
/// film's R, G, B (half float), and the `gbuffer` film's R, G, B beside
/// A, Albedo.*, P.*, N.*, Ns.*, u, v, dzdx, dzdy, Variance.*, RelativeVariance.*,
/// whose dotted names are other layers' channels, never R, G, B
/// themselves. When no layer has R, G and B, the error lists each layer's
/// channels.
pub fn read_exr(path: &Path) -> Result<Image> {
    read_rgb_layer(path).map_err(|e| match exr_channel_list(path) {
        Some(found) => anyhow!("{e} (channels found: {found})"),
        None => e,
    })
}

/// The channel names of every layer of an EXR file, for error messages
/// ("layer 0 [A, Albedo.B, …]"), or None when the header is unreadable.
fn exr_channel_list(path: &Path) -> Option<String> {
    let meta = exr::meta::MetaData::read_from_file(path, false).ok()?;
    let layers: Vec<String> = meta
        .headers
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let names: Vec<String> = h.channels.list.iter().map(|c| c.name.to_string()).collect();
            format!("layer {i} [{}]", names.join(", "))
        })
        .collect();
    Some(layers.join("; "))
}

fn read_rgb_layer(path: &Path) -> Result<Image> {
    use exr::prelude::{read, ReadChannels, ReadLayers, ReadSpecificChannel};
    // The header's size is checked before any pixel is allocated, so that
    // a small file declaring a huge image is an error, not an abort.
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| anyhow!("cannot read the header of EXR {}: {e}", path.display()))?;
    for h in &meta.headers {
        let (w, hh) = (h.layer_size.width() as u64, h.layer_size.height() as u64);
        if w * hh > MAX_PIXELS {
            bail!(
                "EXR {} declares {w}x{hh} pixels, more than mislab reads ({} at most)",
                path.display(),
                MAX_PIXELS
            );
        }
    }
    let exr = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .required("G")
        .required("B")
        .collect_pixels(
            |size, _| Image::new(size.width() as u32, size.height() as u32),
            |img: &mut Image, p, (r, g, b): (f32, f32, f32)| {
                let w = img.width as usize;
                img.data[p.y() * w + p.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| anyhow!("cannot read RGB channels of EXR {}: {e}", path.display()))?;
    Ok(exr.layer_data.channel_data.pixels)
}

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
    use super::*;

    fn scratch_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mislab-image-{tag}-{}", std::process::id()));
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// A deterministic image with awkward values: denormals, negatives,
    /// values far above 1, and a non-square, odd resolution.
    fn pattern(w: u32, h: u32) -> Image {
        let mut img = Image::new(w, h);
        for (i, p) in img.data.iter_mut().enumerate() {
            let x = i as f32;
            *p = [
                x * 0.137 - 3.0,
                (x * 1.7).sin() * 1e4,
                f32::MIN_POSITIVE * 0.5 * (i % 7) as f32,
            ];
        }
        img
    }

    /// Files in `dir` other than `keep` (temporaries that were left over).
    fn leftovers(dir: &Path, keep: &[&str]) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !keep.contains(&n.as_str()))
            .collect()
    }

    #[test]
    fn exr_round_trip_is_bit_exact() {
        let dir = scratch_dir("exr");
        let path = dir.join("a.exr");
        let img = pattern(37, 23);
        write_exr(&path, &img).unwrap();
        let back = read_exr(&path).unwrap();
        assert_eq!((back.width, back.height), (37, 23));
        for (a, b) in img.data.iter().zip(&back.data) {
            for c in 0..3 {
                assert_eq!(a[c].to_bits(), b[c].to_bits());
            }
        }
        assert!(leftovers(&dir, &["a.exr"]).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nonfinite_pixels_are_refused_and_nothing_is_written() {
        let dir = scratch_dir("nan");
        let path = dir.join("bad.exr");
        let mut img = pattern(8, 4);
        img.data[8 * 2 + 5][1] = f32::NAN;
        img.data[30][2] = f32::INFINITY;
        assert_eq!(img.count_nonfinite(), 2);
        assert_eq!(img.first_nonfinite(), Some((5, 2)));
        let err = format!("{:#}", write_exr(&path, &img).unwrap_err());
        assert!(err.contains("2 of 32 pixels"), "{err}");
        assert!(!path.exists());
        assert!(leftovers(&dir, &[]).is_empty());
        // The preview shows them in magenta instead.
        let rgb = tonemap_srgb8(&img, 0.0);
        assert_eq!(&rgb[(8 * 2 + 5) * 3..(8 * 2 + 5) * 3 + 3], &[255, 0, 255]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_keeps_the_previous_file() {
        let dir = scratch_dir("keep");
        let path = dir.join("k.exr");
        let good = pattern(4, 4);
        write_exr(&path, &good).unwrap();
        let mut bad = good.clone();
        bad.data[0][0] = f32::NAN;
        assert!(write_exr(&path, &bad).is_err());
        assert_eq!(read_exr(&path).unwrap(), good);
        // A directory that does not exist: a clear error naming the path.
        let err = format!(
            "{:#}",
            write_exr(&dir.join("no/such/dir/x.exr"), &good).unwrap_err()
        );
        assert!(err.contains("x.exr"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reads_the_tungsten_reference() {
        // MISLAB_SCENES (set by .ci/run), else ../shared/scenes beside the crate.
        let root = std::env::var("MISLAB_SCENES")
            .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/scenes").into());
        let path = Path::new(&root).join("cornell-box/TungstenRender.exr");
        if !path.exists() {
            eprintln!("skipped: {} not present", path.display());
            return;
        }
        let img = read_exr(&path).unwrap();
        assert_eq!((img.width, img.height), (1024, 1024));
        assert_eq!(img.count_nonfinite(), 0);
        let m = img.mean();
        eprintln!("TungstenRender.exr mean {m:?}");
        assert!(m.iter().all(|&c| c > 0.01 && c < 10.0), "{m:?}");
    }

    /// Writes `layers` (each a list of channel names; channel k of layer l
    /// holds the constant (l + 1)·10 + k, in half float) to `path`.
    fn write_layers(path: &Path, layers: &[&[&str]]) {
        use exr::prelude::{
            AnyChannel, AnyChannels, Encoding, FlatSamples, Image as ExrImage, Layer,
            LayerAttributes, WritableImage,
        };
        let n = 6 * 4;
        let layers: Vec<_> = layers
            .iter()
            .enumerate()
            .map(|(l, names)| {
                let channels = names
                    .iter()
                    .enumerate()
                    .map(|(k, name)| {
                        let v = exr::prelude::f16::from_f32(((l + 1) * 10 + k) as f32);
                        AnyChannel::new(*name, FlatSamples::F16(vec![v; n]))
                    })
                    .collect();
                Layer::new(
                    (6, 4),
                    LayerAttributes::named(format!("part{l}").as_str()),
                    Encoding::SMALL_LOSSLESS,
                    AnyChannels::sort(channels),
                )
            })
            .collect();
        ExrImage::from_layers(
            exr::prelude::ImageAttributes::new(exr::prelude::IntegerBounds::from_dimensions((
                6, 4,
            ))),
            layers,
        )
        .write()
        .to_file(path)
        .unwrap();
    }

    /// pbrt-v4's `gbuffer` film layout: R, G, B among A and
    /// the dotted auxiliary channels; and a two-part file whose first part
    /// has only auxiliary channels. R, G, B are the ones read.
    #[test]
    fn reads_rgb_among_pbrt_v4_gbuffer_channels_and_layers() {
        let dir = scratch_dir("gbuffer");
        let gbuffer: &[&str] = &[
            "Albedo.R",
            "Albedo.G",
            "Albedo.B",
            "A",
            "B",
            "G",
            "R",
            "N.X",
            "N.Y",
            "N.Z",
            "P.X",
            "P.Y",
            "P.Z",
            "u",
            "v",
            "Variance.R",
            "Variance.G",
            "Variance.B",
        ];
        let path = dir.join("gbuffer.exr");
        write_layers(&path, &[gbuffer]);
        // Channel k of layer 0 holds 10 + k: R is index 6, G 5, B 4.
        let img = read_exr(&path).unwrap();
        assert_eq!((img.width, img.height), (6, 4));
        assert!(
            img.data.iter().all(|p| *p == [16.0, 15.0, 14.0]),
            "{:?}",
            img.data[0]
        );

        let two = dir.join("two-parts.exr");
        write_layers(
            &two,
            &[&["Albedo.R", "Albedo.G", "Albedo.B"], &["R", "G", "B"]],
        );
        let img = read_exr(&two).unwrap();
        assert_eq!(img.get(5, 3), [20.0, 21.0, 22.0]);

        // No R, G, B anywhere: the error lists what there is.
        let none = dir.join("none.exr");
        write_layers(&none, &[&["Albedo.R", "Albedo.G", "Albedo.B"]]);
        let err = format!("{:#}", read_exr(&none).unwrap_err());
        assert!(
            err.contains("layer 0 [Albedo.B, Albedo.G, Albedo.R]"),
            "{err}"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    /// pbrt-v4's own renders (`shared/scenes/pbrt-v4-refs`, half-float R,
    /// G, B in one part with pbrt's metadata) read as they are; the Cornell
    /// box's image mean is pbrt-v4's (0.13868, 0.09510, 0.02950).
    #[test]
    fn reads_the_pbrt_v4_references() {
        let root = std::env::var("MISLAB_SCENES")
            .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/scenes").into());
        let dir = Path::new(&root).join("pbrt-v4-refs");
        if !dir.is_dir() {
            eprintln!("skipped: {} not present", dir.display());
            return;
        }
        for (file, size) in [
            ("cornell-box-path-maxdepth1-128x128-256spp.exr", (128, 128)),
            ("veach-mis-path-maxdepth3-320x180-512spp.exr", (320, 180)),
            ("veach-bidir-bdpt-maxdepth7-128x128-256spp.exr", (128, 128)),
        ] {
            let img = read_exr(&dir.join(file)).unwrap();
            assert_eq!((img.width, img.height), size, "{file}");
            assert_eq!(img.count_nonfinite(), 0, "{file}");
            eprintln!("{file}: mean {:?}", img.mean());
        }
        let m = read_exr(&dir.join("cornell-box-path-maxdepth1-128x128-256spp.exr"))
            .unwrap()
            .mean();
        for (c, want) in [0.13868, 0.09510, 0.02950].iter().enumerate() {
            assert!((m[c] / want - 1.0).abs() < 1e-3, "{m:?}");
        }
    }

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
