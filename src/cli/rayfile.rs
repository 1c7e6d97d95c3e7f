//! The binary files of `mislab bench rays`, all little-endian, so that the
//! same rays and triangles can be fed to another ray tracer (the Embree
//! harness in `benches/embree/`) and the hits compared:
//!
//! | file | header (16 bytes) | then, per record |
//! |---|---|---|
//! | rays | `MLRAYS01`, u64 count | origin x y z, direction x y z: 6 × f32 |
//! | triangles | `MLTRIS01`, u64 count | p0 xyz, p1 xyz, p2 xyz: 9 × f32 |
//! | hits | `MLHITS01`, u64 count | distance t: f32 (+∞ on a miss), primitive id: u32 (`u32::MAX` on a miss) |
//!
//! Rays have `t ∈ (0, ∞)`; directions need not be unit. Primitive ids are
//! indices into the triangle file (= the scene's shape list).

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use mislab::geometry::Ray;
use mislab::math::Vec3;

pub const RAYS_MAGIC: &[u8; 8] = b"MLRAYS01";
pub const TRIS_MAGIC: &[u8; 8] = b"MLTRIS01";
pub const HITS_MAGIC: &[u8; 8] = b"MLHITS01";

/// Primitive id of a miss in a hits file.
pub const MISS: u32 = u32::MAX;

/// One record of a hits file: distance and primitive id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitRecord {
    pub t: f32,
    pub prim: u32,
}

impl HitRecord {
    pub const NONE: HitRecord = HitRecord {
        t: f32::INFINITY,
        prim: MISS,
    };
}

/// Writes a header and `count` records of `words` 4-byte words each.
fn write_file(
    path: &Path,
    magic: &[u8; 8],
    count: usize,
    mut words: impl FnMut(usize, &mut Vec<u8>),
) -> Result<()> {
    let f =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::new(f);
    w.write_all(magic)?;
    w.write_all(&(count as u64).to_le_bytes())?;
    let mut buf = Vec::new();
    for k in 0..count {
        buf.clear();
        words(k, &mut buf);
        w.write_all(&buf)?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Reads a file of `magic` with records of `words` 4-byte words: the raw
/// words (as u32) of all records.
fn read_file(path: &Path, magic: &[u8; 8], words: usize) -> Result<Vec<u32>> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut r = BufReader::new(f);
    let mut head = [0u8; 16];
    r.read_exact(&mut head)
        .with_context(|| format!("{}: shorter than its header", path.display()))?;
    if &head[..8] != magic {
        bail!(
            "{}: not a {} file (magic {:?})",
            path.display(),
            String::from_utf8_lossy(magic),
            String::from_utf8_lossy(&head[..8])
        );
    }
    let count = u64::from_le_bytes(head[8..].try_into().unwrap()) as usize;
    let mut bytes = Vec::new();
    r.read_to_end(&mut bytes)?;
    if bytes.len() != count * words * 4 {
        bail!(
            "{}: header says {count} records of {} bytes, the file holds {} bytes after it",
            path.display(),
            words * 4,
            bytes.len()
        );
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
        .collect())
}

fn push_f32s(buf: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        buf.extend_from_slice(&x.to_le_bytes());
    }
}

pub fn write_rays(path: &Path, rays: &[Ray]) -> Result<()> {
    write_file(path, RAYS_MAGIC, rays.len(), |k, b| {
        let r = &rays[k];
        push_f32s(b, &r.origin.to_array());
        push_f32s(b, &r.dir.to_array());
    })
}

pub fn read_rays(path: &Path) -> Result<Vec<Ray>> {
    let w = read_file(path, RAYS_MAGIC, 6)?;
    let f = |k: usize| f32::from_bits(w[k]);
    Ok((0..w.len() / 6)
        .map(|r| {
            let k = 6 * r;
            Ray::new(
                Vec3::new(f(k), f(k + 1), f(k + 2)),
                Vec3::new(f(k + 3), f(k + 4), f(k + 5)),
            )
        })
        .collect())
}

pub fn write_triangles(path: &Path, tris: &[[Vec3; 3]]) -> Result<()> {
    write_file(path, TRIS_MAGIC, tris.len(), |k, b| {
        for p in &tris[k] {
            push_f32s(b, &p.to_array());
        }
    })
}

#[cfg(test)]
pub fn read_triangles(path: &Path) -> Result<Vec<[Vec3; 3]>> {
    let w = read_file(path, TRIS_MAGIC, 9)?;
    let f = |k: usize| f32::from_bits(w[k]);
    let v = |k: usize| Vec3::new(f(k), f(k + 1), f(k + 2));
    Ok((0..w.len() / 9)
        .map(|t| [v(9 * t), v(9 * t + 3), v(9 * t + 6)])
        .collect())
}

pub fn write_hits(path: &Path, hits: &[HitRecord]) -> Result<()> {
    write_file(path, HITS_MAGIC, hits.len(), |k, b| {
        b.extend_from_slice(&hits[k].t.to_le_bytes());
        b.extend_from_slice(&hits[k].prim.to_le_bytes());
    })
}

pub fn read_hits(path: &Path) -> Result<Vec<HitRecord>> {
    let w = read_file(path, HITS_MAGIC, 2)?;
    Ok(w.chunks_exact(2)
        .map(|c| HitRecord {
            t: f32::from_bits(c[0]),
            prim: c[1],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_round_trip_and_reject_wrong_kinds() {
        let dir = std::env::temp_dir().join(format!("mislab-rayfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rays = vec![
            Ray::new(Vec3::new(1.0, -2.0, 3.5), Vec3::new(0.0, 0.6, -0.8)),
            Ray::new(Vec3::ZERO, Vec3::X),
        ];
        let tris = vec![[Vec3::X, Vec3::Y, Vec3::new(0.0, 0.0, -7.25)]];
        let hits = vec![HitRecord { t: 2.5, prim: 7 }, HitRecord::NONE];
        let (pr, pt, ph) = (dir.join("r"), dir.join("t"), dir.join("h"));
        write_rays(&pr, &rays).unwrap();
        write_triangles(&pt, &tris).unwrap();
        write_hits(&ph, &hits).unwrap();
        // Header 16 bytes, then 24 bytes per ray (the documented layout).
        assert_eq!(std::fs::metadata(&pr).unwrap().len(), 16 + 2 * 24);
        let back = read_rays(&pr).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!((back[0].origin, back[0].dir), (rays[0].origin, rays[0].dir));
        assert_eq!(read_triangles(&pt).unwrap(), tris);
        assert_eq!(read_hits(&ph).unwrap(), hits);
        let err = read_rays(&pt).unwrap_err().to_string();
        assert!(err.contains("not a MLRAYS01 file"), "{err}");
        // A truncated file is refused, not read short.
        let bytes = std::fs::read(&pr).unwrap();
        std::fs::write(&pr, &bytes[..bytes.len() - 4]).unwrap();
        assert!(read_rays(&pr).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
