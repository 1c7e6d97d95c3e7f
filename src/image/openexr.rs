//! Linear float RGB OpenEXR files: encoding and writing (refusing
//! non-finite pixels), and reading the R, G, B channels of any layer
//! layout (pbrt-v4's `rgb` and `gbuffer` films included).

use std::io::Cursor;
use std::path::Path;

use anyhow::{anyhow, bail, Result};

use super::{check_shape, write_bytes_atomically, Image};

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

#[cfg(test)]
mod tests {
    use super::super::tests::{leftovers, pattern, scratch_dir};
    use super::super::tonemap_srgb8;
    use super::*;
    use std::fs;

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
}
