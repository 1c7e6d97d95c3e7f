//! Fuzz loops of the pbrt scene loader and the PLY parser (issue 13): the
//! shared pbrt scenes (`$MISLAB_SCENES`, skipped with a message when
//! absent), a small pbrt text written here (so that the loop always runs)
//! and two small PLY files (ASCII and binary) are mutated by random byte
//! flips, truncations and numeric mutations (a number replaced by 0, −1,
//! 1e308, NaN, 2^32, …), with a fixed seed and a bounded count; every
//! mutant must load or fail with an error, never panic. The loops stop
//! early after a time budget (a few seconds in all), so that a slow
//! machine runs fewer mutants, never a longer test; each prints how many
//! it ran.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mislab::scene::pbrt::ply::parse_ply;

/// xorshift64*: the mutations' random numbers, fixed seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "4294967296",
    "4294967295",
    "-2147483649",
    "99999999999999999999",
    "0.0000001",
    "1e38",
    "3.4e39",
    "-0",
];

/// One mutant of `bytes`: a byte flip, a truncation, or a number replaced.
fn mutate(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = bytes.to_vec();
    match rng.below(3) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(b.len());
                b[at] = rng.next() as u8;
            }
        }
        1 => b.truncate(rng.below(b.len())),
        _ => {
            // the k-th run of digits (with sign, point and exponent)
            let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
            let starts: Vec<usize> = (0..b.len())
                .filter(|&i| b[i].is_ascii_digit() && (i == 0 || !is_num(b[i - 1])))
                .collect();
            if starts.is_empty() {
                return b;
            }
            let s = starts[rng.below(starts.len())];
            let mut e = s;
            while e < b.len() && is_num(b[e]) {
                e += 1;
            }
            let with = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
            b.splice(s..e, with.iter().copied());
        }
    }
    b
}

/// Runs `check` on up to `count` mutants of `seed_bytes` within `budget`;
/// returns how many ran. `check` must not panic.
fn fuzz(
    what: &str,
    seed_bytes: &[u8],
    count: usize,
    budget: Duration,
    rng: &mut Rng,
    mut check: impl FnMut(&[u8]),
) -> usize {
    let t0 = Instant::now();
    let mut n = 0;
    while n < count && t0.elapsed() < budget {
        let m = mutate(seed_bytes, rng);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&m)));
        if r.is_err() {
            let keep = std::env::temp_dir().join(format!("mislab-fuzz-panic-{what}"));
            std::fs::write(&keep, &m).unwrap();
            panic!("{what}: mutant {n} panicked (kept in {})", keep.display());
        }
        n += 1;
    }
    eprintln!(
        "fuzz {what}: {n} mutants in {:.2} s, no panic",
        t0.elapsed().as_secs_f64()
    );
    n
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Loads `text` as `dir/scene.pbrt` (with `dir/models` linked to the
/// original's models when there are any): Ok or Err, never a panic.
fn load_pbrt(dir: &Path, text: &[u8]) {
    let path = dir.join("scene.pbrt");
    std::fs::write(&path, text).unwrap();
    let _ = mislab::scene::pbrt::load(&path);
}

const SMALL_PBRT: &str = r#"LookAt 0 1 6.8  0 1 0  0 1 0
Camera "perspective" "float fov" [ 40 ] "float lensradius" [ 0.01 ] "float focaldistance" [ 6 ]
Film "rgb" "integer xresolution" [ 16 ] "integer yresolution" [ 12 ]
Sampler "independent" "integer pixelsamples" [ 4 ]
Integrator "path" "integer maxdepth" [ 5 ]
WorldBegin
Material "diffuse" "rgb reflectance" [ 0.5 0.4 0.3 ]
Shape "trianglemesh" "point3 P" [ -1 0 -1  1 0 -1  1 0 1  -1 0 1 ]
    "integer indices" [ 0 1 2  0 2 3 ] "normal N" [ 0 1 0  0 1 0  0 1 0  0 1 0 ]
AttributeBegin
  Translate 0 2 0
  AreaLightSource "diffuse" "rgb L" [ 4 4 4 ]
  Shape "sphere" "float radius" [ 0.25 ]
AttributeEnd
AttributeBegin
  Material "conductor" "rgb eta" [ 0.2 0.9 1.1 ] "rgb k" [ 3.9 2.4 2.2 ] "float roughness" [ 0.1 ]
  Shape "trianglemesh" "point3 P" [ -1 0 -2  1 0 -2  -1 2 -2  1 2 -2 ] "integer indices" [ 0 1 2  2 1 3 ]
AttributeEnd
Material "dielectric" "float eta" [ 1.5 ]
Shape "trianglemesh" "point3 P" [ 0 0.5 0  0.5 0.5 0  0 1 0 ] "integer indices" [ 0 1 2 ]
"#;

/// A tetrahedron as ASCII PLY.
fn ascii_ply() -> Vec<u8> {
    b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
element face 4\nproperty list uchar int vertex_indices\nend_header\n\
0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n4 1 2 3 0\n"
        .to_vec()
}

/// The same tetrahedron as binary little-endian PLY.
fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n\
property float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]] {
        for x in v {
            b.extend(x.to_le_bytes());
        }
    }
    for f in [[0i32, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]] {
        b.push(3);
        for i in f {
            b.extend(i.to_le_bytes());
        }
    }
    b
}

#[test]
fn the_pbrt_loader_never_panics_on_mutated_scenes() {
    let mut rng = Rng(0x5eed_2026_0013);
    let d = tmp("pbrt");
    assert!(mislab::scene::pbrt::load(&{
        let p = d.join("ok.pbrt");
        std::fs::write(&p, SMALL_PBRT).unwrap();
        p
    })
    .is_ok());
    // found by this loop: an eta beyond f32 range panicked in Dielectric::new
    let big_eta = SMALL_PBRT.replace("\"float eta\" [ 1.5 ]", "\"float eta\" [ 3.4e39 ]");
    assert_ne!(big_eta, SMALL_PBRT);
    std::fs::write(d.join("eta.pbrt"), &big_eta).unwrap();
    let e = format!(
        "{:#}",
        mislab::scene::pbrt::load(&d.join("eta.pbrt"))
            .err()
            .expect("an eta beyond f32 range is an error")
    );
    assert!(
        e.contains("eta must be a positive number within f32 range"),
        "{e}"
    );
    let n = fuzz(
        "small pbrt",
        SMALL_PBRT.as_bytes(),
        300,
        Duration::from_secs(2),
        &mut rng,
        |m| load_pbrt(&d, m),
    );
    assert!(n >= 20, "only {n} mutants ran");
    match std::env::var_os("MISLAB_SCENES").map(PathBuf::from) {
        None => eprintln!("fuzz: MISLAB_SCENES not set, shared scenes skipped"),
        Some(root) => {
            for scene in ["cornell-box", "veach-mis", "veach-bidir"] {
                let src = root.join(scene).join("scene-v4.pbrt");
                let Ok(text) = std::fs::read(&src) else {
                    eprintln!("fuzz: {} missing, skipped", src.display());
                    continue;
                };
                let dir = tmp(scene);
                let models = root.join(scene).join("models");
                if models.is_dir() {
                    std::os::unix::fs::symlink(&models, dir.join("models")).unwrap();
                }
                fuzz(
                    scene,
                    &text,
                    100,
                    Duration::from_millis(1500),
                    &mut rng,
                    |m| load_pbrt(&dir, m),
                );
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_ply_parser_never_panics_on_mutated_files() {
    let mut rng = Rng(0x5eed_2026_0131);
    assert_eq!(parse_ply(&ascii_ply()).unwrap().indices.len(), 5 * 3);
    assert!(parse_ply(&binary_ply()).is_ok());
    for (what, bytes) in [("ascii ply", ascii_ply()), ("binary ply", binary_ply())] {
        let n = fuzz(what, &bytes, 300, Duration::from_secs(1), &mut rng, |m| {
            let _ = parse_ply(m);
        });
        assert!(n >= 20, "only {n} mutants ran");
    }
    if let Some(root) = std::env::var_os("MISLAB_SCENES").map(PathBuf::from) {
        let p = root.join("veach-bidir/models/Mesh003.ply");
        if let Ok(bytes) = std::fs::read(&p) {
            fuzz(
                "Mesh003.ply",
                &bytes,
                200,
                Duration::from_secs(1),
                &mut rng,
                |m| {
                    let _ = parse_ply(m);
                },
            );
        }
    }
}
