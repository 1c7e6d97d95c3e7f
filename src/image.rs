//! Images and their files: the linear RGB [`Image`] and the atomic writing
//! every image file goes through; linear float RGB OpenEXR (the
//! measurement) in `openexr`, a tone-mapped 8-bit sRGB PNG preview in
//! `preview`.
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

mod openexr;
mod preview;

pub use openexr::{encode_exr, read_exr, write_exr, MAX_PIXELS};
pub use preview::{srgb_oetf, tonemap_srgb8, write_png_preview};

use std::fs;
use std::io::Write;
use std::path::Path;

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

/// Runs `write(tmp)` on a temporary sibling of `path` (a
/// `tempfile::NamedTempFile` in the same directory, so the final rename
/// is atomic, named `.<file name>.<random>.tmp.<ext>`: the original
/// extension is kept last because some encoders pick the format from it),
/// then persists (renames) it to `path`. On any error the temporary file
/// is removed and `path` is left as it was (absent or the previous
/// version).
fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| anyhow!("output path {} has no file name", path.display()))?
        .to_string_lossy();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let result: Result<()> = (|| {
        let (prefix, suffix) = (format!(".{name}."), format!(".tmp.{ext}"));
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(&suffix);
        // the mode File::create uses (before the umask), not tempfile's 0600
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder
            .tempfile_in(dir)
            .with_context(|| format!("cannot create a temporary file in {}", dir.display()))?;
        write(tmp.path())?;
        tmp.persist(path).map_err(|e| {
            anyhow!(
                "cannot rename {} to {}: {}",
                e.file.path().display(),
                path.display(),
                e.error
            )
        })?;
        Ok(())
    })();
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// An atomically written file gets the permissions `File::create`
    /// gives (the umask applied to 0666), not the temporary file's 0600,
    /// and replaces an existing file without leaving a temporary behind.
    #[cfg(unix)]
    #[test]
    fn atomic_writes_keep_the_usual_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let d = scratch_dir("perm");
        let plain = d.join("plain.txt");
        fs::write(&plain, b"x").unwrap();
        let atomic = d.join("atomic.txt");
        write_bytes_atomically(&atomic, b"first").unwrap();
        write_bytes_atomically(&atomic, b"second").unwrap();
        assert_eq!(fs::read(&atomic).unwrap(), b"second");
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
        assert_eq!(
            fs::read_dir(&d).unwrap().count(),
            2,
            "no temporary file left"
        );
        // a missing directory is an error naming the file, nothing is created
        let e = write_bytes_atomically(&d.join("no/such/f.txt"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("f.txt"), "{e:#}");
        fs::remove_dir_all(&d).unwrap();
    }

    pub(super) fn scratch_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mislab-image-{tag}-{}", std::process::id()));
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// A deterministic image with awkward values: denormals, negatives,
    /// values far above 1, and a non-square, odd resolution.
    pub(super) fn pattern(w: u32, h: u32) -> Image {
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
    pub(super) fn leftovers(dir: &Path, keep: &[&str]) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !keep.contains(&n.as_str()))
            .collect()
    }
}
