//! The file of one unit of work in a shard (`<out>.shards/K/<unit>.unit`),
//! format version [`UNIT_FORMAT_VERSION`]:
//!
//! ```text
//! line 1   JSON header: format "mislab-shard-unit", version, spec_hash,
//!          shards N, shard K, the unit, content ("render" | "cached"),
//!          payload_bytes, checksum (16 hex digits)
//! then     payload_bytes bytes: the unit's RenderOutput and its time
//! ```
//!
//! The payload is everything `checkpoint::update` folds from one run (or the
//! reference from one batch), exactly as rendered: images as f32 little
//! endian, counts as u64, times as f64, so that folding it back gives the
//! same bits as folding the render directly. Encoding, all little endian:
//! image = u32 width, u32 height, 3·w·h f32; string = u32 length, UTF-8;
//! then image, u32 count + (string, image, image) per pyramid strategy,
//! u32 count + image per oracle entry, u64 nonfinite, u64 rays, u32 count +
//! string per note, u32 count + (u32 passes, image, f64 time) per snapshot,
//! f64 seconds of the estimator's run alone, u32 1 + f64 seconds of the
//! pyramid pass for the pyramid owner's runs (else u32 0, f64 0), then
//! (version 2) u32 count + image per length (`RenderOutput::lengths`),
//! u32 count + image per in-pass covariance image, and u32 count + image
//! per path class (README "Path classes": "other" last; 0 without
//! classes). Not carried: pilot tables. "cached" marks a reference batch that
//! was not rendered because the reference was already in the cache (empty
//! payload). The checksum ([`checksum`]) covers the payload; a truncated
//! or altered file is refused.

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};

use super::shard::Unit;
use crate::image::{write_bytes_atomically, Image};
use crate::transport::RenderOutput;

/// Version of the unit file format; files of another version are refused.
pub const UNIT_FORMAT_VERSION: u32 = 2;
const UNIT_FORMAT: &str = "mislab-shard-unit";

/// What the first line of a unit file says.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct UnitHeader {
    pub format: String,
    pub version: u32,
    pub spec_hash: String,
    pub shards: u32,
    pub shard: u32,
    pub unit: Unit,
    /// "render" (a rendered run or batch) or "cached" (reference batch
    /// skipped because the reference was cached; empty payload).
    pub content: String,
    pub payload_bytes: u64,
    pub checksum: String,
}

/// A 64-bit checksum of `bytes` (word-wise multiply-xorshift, not
/// cryptographic): detects truncation and accidental corruption.
pub fn checksum(bytes: &[u8]) -> u64 {
    const M: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut h: u64 = 0x6A09_E667_F3BC_C909 ^ bytes.len() as u64;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let x = u64::from_le_bytes(w.try_into().expect("8 bytes"));
        h = (h ^ x).wrapping_mul(M).rotate_left(29);
    }
    for &b in words.remainder() {
        h = (h ^ b as u64).wrapping_mul(M).rotate_left(29);
    }
    h ^ (h >> 31)
}

struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, v: u32) {
        self.0.extend(v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend(v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend(v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend(s.as_bytes());
    }
    fn image(&mut self, img: &Image) {
        self.u32(img.width);
        self.u32(img.height);
        for px in &img.data {
            for c in px {
                self.0.extend(c.to_le_bytes());
            }
        }
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8]> {
        ensure!(self.0.len() >= n, "payload ends early");
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into()?))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into()?))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into()?))
    }
    fn str(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        Ok(String::from_utf8(self.take(n)?.to_vec())?)
    }
    fn image(&mut self) -> Result<Image> {
        let (width, height) = (self.u32()?, self.u32()?);
        let n = width as usize * height as usize;
        let raw = self.take(n * 12)?;
        let data = raw
            .chunks_exact(12)
            .map(|p| {
                let f = |k: usize| f32::from_le_bytes(p[4 * k..4 * k + 4].try_into().unwrap());
                [f(0), f(1), f(2)]
            })
            .collect();
        Ok(Image {
            width,
            height,
            data,
        })
    }
}

/// The payload bytes of a rendered unit.
pub fn encode(out: &RenderOutput, seconds: f64, pyramid_seconds: Option<f64>) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    w.image(&out.image);
    w.u32(out.pyramid.len() as u32);
    for (name, u, wt) in &out.pyramid {
        w.str(name);
        w.image(u);
        w.image(wt);
    }
    w.u32(out.oracle.len() as u32);
    for o in &out.oracle {
        w.image(o);
    }
    w.u64(out.nonfinite);
    w.u64(out.rays);
    w.u32(out.notes.len() as u32);
    for n in &out.notes {
        w.str(n);
    }
    w.u32(out.snapshots.len() as u32);
    for (passes, img, t) in &out.snapshots {
        w.u32(*passes);
        w.image(img);
        w.f64(*t);
    }
    w.f64(seconds);
    w.u32(pyramid_seconds.is_some() as u32);
    w.f64(pyramid_seconds.unwrap_or(0.0));
    for list in [&out.lengths, &out.covariance, &out.classes] {
        w.u32(list.len() as u32);
        for img in list {
            w.image(img);
        }
    }
    w.0
}

/// The render and its time back from payload bytes (`encode`'s inverse).
pub fn decode(bytes: &[u8]) -> Result<(RenderOutput, f64, Option<f64>)> {
    let mut r = Reader(bytes);
    let image = r.image()?;
    let pyramid = (0..r.u32()?)
        .map(|_| Ok((r.str()?, r.image()?, r.image()?)))
        .collect::<Result<Vec<_>>>()?;
    let oracle = (0..r.u32()?)
        .map(|_| r.image())
        .collect::<Result<Vec<_>>>()?;
    let nonfinite = r.u64()?;
    let rays = r.u64()?;
    let notes = (0..r.u32()?).map(|_| r.str()).collect::<Result<Vec<_>>>()?;
    let snapshots = (0..r.u32()?)
        .map(|_| Ok((r.u32()?, r.image()?, r.f64()?)))
        .collect::<Result<Vec<_>>>()?;
    let seconds = r.f64()?;
    let has_pyramid_time = r.u32()? == 1;
    let pyramid_seconds = r.f64()?;
    let lengths = (0..r.u32()?)
        .map(|_| r.image())
        .collect::<Result<Vec<_>>>()?;
    let covariance = (0..r.u32()?)
        .map(|_| r.image())
        .collect::<Result<Vec<_>>>()?;
    let classes = (0..r.u32()?)
        .map(|_| r.image())
        .collect::<Result<Vec<_>>>()?;
    ensure!(
        r.0.is_empty(),
        "{} bytes after the payload's end",
        r.0.len()
    );
    Ok((
        RenderOutput {
            image,
            pyramid,
            oracle,
            nonfinite,
            notes,
            rays,
            snapshots,
            classes,
            pilot: None,
            lengths,
            covariance,
        },
        seconds,
        has_pyramid_time.then_some(pyramid_seconds),
    ))
}

/// A unit file's header and the offset of its payload.
fn split(bytes: &[u8], path: &Path) -> Result<(UnitHeader, usize)> {
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .with_context(|| format!("{}: no header line (truncated?)", path.display()))?;
    let header: UnitHeader = serde_json::from_slice(&bytes[..nl])
        .with_context(|| format!("{}: unreadable header", path.display()))?;
    if header.format != UNIT_FORMAT || header.version != UNIT_FORMAT_VERSION {
        bail!(
            "{}: format {} version {}, this mislab reads {UNIT_FORMAT} version {UNIT_FORMAT_VERSION}",
            path.display(),
            header.format,
            header.version
        );
    }
    Ok((header, nl + 1))
}

/// Writes a unit file atomically (temporary file, then rename).
pub fn write(path: &Path, mut header: UnitHeader, payload: &[u8]) -> Result<()> {
    header.format = UNIT_FORMAT.into();
    header.version = UNIT_FORMAT_VERSION;
    header.payload_bytes = payload.len() as u64;
    header.checksum = format!("{:016x}", checksum(payload));
    let mut bytes = serde_json::to_vec(&header)?;
    bytes.push(b'\n');
    bytes.extend_from_slice(payload);
    write_bytes_atomically(path, &bytes)
}

/// Reads only the header line of a unit file (no checksum test).
pub fn read_header(path: &Path) -> Result<UnitHeader> {
    use std::io::BufRead;
    let f = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut line = Vec::new();
    std::io::BufReader::new(f)
        .read_until(b'\n', &mut line)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(split(&line, path)?.0)
}

/// Reads a unit file whole and tests its length and checksum.
pub fn read(path: &Path) -> Result<(UnitHeader, Vec<u8>)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let (header, start) = split(&bytes, path)?;
    let payload = &bytes[start..];
    if payload.len() as u64 != header.payload_bytes {
        bail!(
            "{}: corrupt shard file: {} payload bytes, the header says {} (truncated?)",
            path.display(),
            payload.len(),
            header.payload_bytes
        );
    }
    let sum = format!("{:016x}", checksum(payload));
    if sum != header.checksum {
        bail!(
            "{}: corrupt shard file: checksum {sum}, the header says {}",
            path.display(),
            header.checksum
        );
    }
    Ok((header, payload.to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: f32) -> Image {
        Image {
            width: 2,
            height: 1,
            data: vec![[v, -v, 1.0 / 3.0], [f32::MIN_POSITIVE, v * v, 7.0]],
        }
    }

    #[test]
    fn payload_round_trips_bit_for_bit_and_corruption_is_caught() {
        let out = RenderOutput {
            image: img(0.1),
            pyramid: vec![("C[0,1]".into(), img(0.2), img(0.3))],
            oracle: vec![img(0.4)],
            nonfinite: 3,
            notes: vec!["a note".into()],
            rays: 12345,
            snapshots: vec![(1, img(0.5), 0.25), (2, img(0.6), 0.5)],
            classes: vec![img(0.7), img(0.8)],
            pilot: None,
            lengths: Vec::new(),
            covariance: Vec::new(),
        };
        let bytes = encode(&out, 1.5, Some(2.5));
        let (back, t, pt) = decode(&bytes).unwrap();
        assert_eq!(encode(&back, t, pt), bytes);
        assert_eq!(pt, Some(2.5));
        assert_eq!(back.image.data, out.image.data);
        assert_eq!(back.classes.len(), 2);
        assert_eq!(back.classes[1].data, out.classes[1].data);
        assert_eq!(t, 1.5);
        // truncation and one flipped bit change the checksum
        assert_ne!(checksum(&bytes), checksum(&bytes[..bytes.len() - 1]));
        let mut flipped = bytes.clone();
        flipped[17] ^= 4;
        assert_ne!(checksum(&bytes), checksum(&flipped));
        assert!(decode(&bytes[..bytes.len() - 3]).is_err());
    }
}
