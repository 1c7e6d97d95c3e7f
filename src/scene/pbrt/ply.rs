//! Reader of PLY meshes (`Shape "plymesh"`): ASCII, binary little- and
//! big-endian; vertex positions `x y z`, optional normals `nx ny nz` and
//! texture coordinates (`u v`, `s t`, `texture_u texture_v`,
//! `texture_s texture_t`), faces
//! as a list property `vertex_indices` (or `vertex_index`) of triangles,
//! quads (split along the 0–2 diagonal) or larger polygons (fanned).
//! Every other element and property is skipped. A malformed file is an
//! error naming the file and what is wrong, never a panic.
//!
//! Hand-written on purpose: `ply-rs` and `ply-rs-bw` read the shared
//! scenes' binary PLYs identically but about 20× slower (README,
//! "Dependencies").

use anyhow::{bail, Context, Result};

use crate::math::{Vec2, Vec3};

/// A triangulated PLY mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyMesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates (`u v`, `s t`, `texture_u
    /// texture_v` or `texture_s texture_t`), when present.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangle indices, in triples.
    pub indices: Vec<u32>,
    /// Faces with more than four vertices (fan-triangulated).
    pub polygons: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for list properties.
    list: Option<Scalar>,
    ty: Scalar,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Le,
    Be,
}

/// The data section, read value by value.
struct Reader<'a> {
    format: Format,
    data: &'a [u8],
    pos: usize,
    words: std::str::SplitAsciiWhitespace<'a>,
}

impl Reader<'_> {
    fn read(&mut self, ty: Scalar) -> Result<f64> {
        if self.format == Format::Ascii {
            let w = self.words.next().context("unexpected end of ASCII data")?;
            return w
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("bad ASCII value '{w}'"));
        }
        let n = ty.size();
        let Some(b) = self.data.get(self.pos..self.pos + n) else {
            bail!("unexpected end of binary data at byte {}", self.pos);
        };
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.format == Format::Be {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
}

/// Reads and triangulates the PLY file at `path`.
pub fn read_ply(path: &std::path::Path) -> Result<PlyMesh> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read PLY file {}", path.display()))?;
    parse_ply(&bytes).with_context(|| format!("malformed PLY file {}", path.display()))
}

/// Parses PLY data (header and body).
pub fn parse_ply(bytes: &[u8]) -> Result<PlyMesh> {
    const END: &[u8] = b"end_header";
    let end = bytes
        .windows(END.len())
        .position(|w| w == END)
        .context("no 'end_header' line")?;
    let mut body = end + END.len();
    while body < bytes.len() && bytes[body] != b'\n' {
        body += 1;
    }
    body = (body + 1).min(bytes.len());
    let header = std::str::from_utf8(&bytes[..end]).context("header is not text")?;
    let mut lines = header.lines().map(str::trim);
    if lines.next() != Some("ply") {
        bail!("does not start with 'ply'");
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Le,
                    "binary_big_endian" => Format::Be,
                    _ => bail!("unknown format '{f}'"),
                })
            }
            ["element", name, count] => {
                let count: usize = count
                    .parse()
                    .with_context(|| format!("bad element count '{count}'"))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, it, name] => {
                let e = elements.last_mut().context("property before any element")?;
                let ct =
                    Scalar::parse(ct).with_context(|| format!("bad list count type '{ct}'"))?;
                let it = Scalar::parse(it).with_context(|| format!("bad list item type '{it}'"))?;
                e.props.push(Property {
                    name: name.to_string(),
                    list: Some(ct),
                    ty: it,
                });
            }
            ["property", ty, name] => {
                let e = elements.last_mut().context("property before any element")?;
                let ty = Scalar::parse(ty).with_context(|| format!("bad property type '{ty}'"))?;
                e.props.push(Property {
                    name: name.to_string(),
                    list: None,
                    ty,
                });
            }
            _ => bail!("bad header line '{line}'"),
        }
    }
    let format = format.context("no 'format' line")?;
    let data = &bytes[body..];
    // Cheap sanity bound before allocating: every item takes at least one
    // byte (binary) or two characters (ASCII).
    let min_bytes: usize = elements
        .iter()
        .map(|e| {
            e.count.saturating_mul(
                e.props
                    .iter()
                    .map(|p| if p.list.is_some() { 1 } else { p.ty.size() })
                    .sum::<usize>(),
            )
        })
        .fold(0usize, |a, b| a.saturating_add(b));
    let per = if format == Format::Ascii { 2 } else { 1 };
    if min_bytes > data.len().saturating_mul(per) {
        bail!(
            "element counts need at least {min_bytes} bytes of data, the file has {}",
            data.len()
        );
    }
    let text = if format == Format::Ascii {
        std::str::from_utf8(data).context("ASCII data is not text")?
    } else {
        ""
    };
    let mut r = Reader {
        format,
        data,
        pos: 0,
        words: text.split_ascii_whitespace(),
    };
    let mut mesh = PlyMesh::default();
    let mut normals = Vec::new();
    for e in &elements {
        let idx = |n: &str| e.props.iter().position(|p| p.name == n && p.list.is_none());
        match e.name.as_str() {
            "vertex" => {
                let (Some(x), Some(y), Some(z)) = (idx("x"), idx("y"), idx("z")) else {
                    bail!("vertex element without x, y, z");
                };
                let n = match (idx("nx"), idx("ny"), idx("nz")) {
                    (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                    _ => None,
                };
                let uv = [
                    ("u", "v"),
                    ("s", "t"),
                    ("texture_u", "texture_v"),
                    ("texture_s", "texture_t"),
                ]
                .iter()
                .find_map(|(a, b)| Some([idx(a)?, idx(b)?]));
                let mut uvs = Vec::new();
                let mut vals = vec![0f64; e.props.len()];
                for _ in 0..e.count {
                    for (k, p) in e.props.iter().enumerate() {
                        vals[k] = read_prop(&mut r, p)?;
                    }
                    mesh.positions
                        .push(Vec3::new(vals[x] as f32, vals[y] as f32, vals[z] as f32));
                    if let Some([a, b, c]) = n {
                        normals.push(Vec3::new(vals[a] as f32, vals[b] as f32, vals[c] as f32));
                    }
                    if let Some([a, b]) = uv {
                        uvs.push(Vec2::new(vals[a] as f32, vals[b] as f32));
                    }
                }
                if uv.is_some() {
                    mesh.uvs = Some(uvs);
                }
                if n.is_some() {
                    mesh.normals = Some(std::mem::take(&mut normals));
                }
            }
            "face" => {
                let list = e
                    .props
                    .iter()
                    .position(|p| {
                        p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index")
                    })
                    .context("face element without a vertex_indices list")?;
                let mut face = Vec::new();
                for _ in 0..e.count {
                    for (k, p) in e.props.iter().enumerate() {
                        if k != list {
                            read_prop(&mut r, p)?;
                            continue;
                        }
                        let n = r.read(p.list.unwrap())?;
                        if !(3.0..=1024.0).contains(&n) || n.fract() != 0.0 {
                            bail!("face with {n} vertices");
                        }
                        face.clear();
                        for _ in 0..n as usize {
                            let i = r.read(p.ty)?;
                            if i < 0.0 || i.fract() != 0.0 || i >= mesh.positions.len() as f64 {
                                bail!(
                                    "vertex index {i} out of range ({} vertices read)",
                                    mesh.positions.len()
                                );
                            }
                            face.push(i as u32);
                        }
                        if face.len() > 4 {
                            mesh.polygons += 1;
                        }
                        for j in 1..face.len() - 1 {
                            mesh.indices
                                .extend_from_slice(&[face[0], face[j], face[j + 1]]);
                        }
                    }
                }
            }
            _ => {
                for _ in 0..e.count {
                    for p in &e.props {
                        read_prop(&mut r, p)?;
                    }
                }
            }
        }
    }
    if mesh.positions.is_empty() {
        bail!("no vertices");
    }
    Ok(mesh)
}

/// Reads one property; a list's items are skipped (returns its length).
fn read_prop(r: &mut Reader, p: &Property) -> Result<f64> {
    match p.list {
        None => r.read(p.ty),
        Some(ct) => {
            let n = r.read(ct)?;
            if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                bail!("bad list length {n} of property '{}'", p.name);
            }
            for _ in 0..n as usize {
                r.read(p.ty)?;
            }
            Ok(n)
        }
    }
}
