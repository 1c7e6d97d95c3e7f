//! PLY meshes in the pbrt-v4 loader: ASCII and binary files (normals,
//! quads split in two), malformed ones (truncated, bad indices, bad
//! headers) as errors rather than panics, and a `plymesh` shape through
//! the loader with its error naming the directive and the file.

use mislab::math::Vec3;
use mislab::scene::pbrt::load;
use mislab::scene::pbrt::ply::parse_ply;

use super::{tmp, write, HEADER, LIGHT};

fn binary_ply(faces: &[&[u32]], truncate: usize) -> Vec<u8> {
    let verts = [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment test\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        faces.len()
    )
    .into_bytes();
    for v in verts {
        for x in v.iter().chain([0f32, 0.0, 1.0].iter()) {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in faces {
        b.push(f.len() as u8);
        for i in *f {
            b.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    b.truncate(b.len() - truncate);
    b
}

#[test]
fn ply_ascii_binary_and_malformed() {
    let ascii = b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
        element face 2\nproperty list uchar uint vertex_indices\nend_header\n\
        0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 2\n3 0 1 2\n4 0 1 2 3\n";
    let m = parse_ply(ascii).unwrap();
    assert_eq!(m.positions.len(), 5);
    assert_eq!(
        m.indices,
        vec![0, 1, 2, 0, 1, 2, 0, 2, 3],
        "triangle then quad split 0-2"
    );
    assert!(m.normals.is_none());
    let m = parse_ply(&binary_ply(&[&[0, 1, 2, 3]], 0)).unwrap();
    assert_eq!(m.indices.len(), 6);
    assert_eq!(m.normals.as_ref().unwrap()[2], Vec3::Z);
    // Malformed files are errors, not panics.
    let bad: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", binary_ply(&[&[0, 1, 2, 3]], 3)),
        ("index", binary_ply(&[&[0, 1, 7]], 0)),
        ("degenerate face", binary_ply(&[&[0, 1]], 0)),
        ("no header end", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec()),
        ("not ply", b"plx\nend_header\n".to_vec()),
        ("huge count", b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec()),
        ("bad type", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n".to_vec()),
        ("ascii short", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1\n".to_vec()),
        ("ascii junk", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 zero 0\n".to_vec()),
        ("no xyz", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n0\n".to_vec()),
    ];
    for (what, bytes) in &bad {
        assert!(parse_ply(bytes).is_err(), "{what} must be an error");
    }
    // Through the loader: the mesh, its normals, and a malformed file's
    // error naming the directive and the file.
    let d = tmp("ply");
    write(&d, "models/quad.ply", &binary_ply(&[&[0, 1, 2, 3]], 0));
    write(&d, "models/bad.ply", &binary_ply(&[&[0, 1, 2, 3]], 5));
    let good = write(
        &d,
        "good.pbrt",
        format!("{HEADER}{LIGHT}Shape \"plymesh\" \"string filename\" \"models/quad.ply\"\n")
            .as_bytes(),
    );
    let s = load(&good).unwrap();
    assert_eq!(s.shapes.len(), 3);
    let bad = write(
        &d,
        "bad.pbrt",
        format!("{HEADER}{LIGHT}Shape \"plymesh\" \"string filename\" \"models/bad.ply\"\n")
            .as_bytes(),
    );
    let e = format!("{:#}", load(&bad).err().expect("must fail"));
    assert!(
        e.contains("bad.pbrt:8:1") && e.contains("bad.ply") && e.contains("end of binary data"),
        "{e}"
    );
}
