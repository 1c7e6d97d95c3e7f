//! Image textures for a diffuse or coated-diffuse reflectance (`Texture "spectrum"
//! "imagemap"`, `src/scene/pbrt/textures.rs`): decoding of a PNG (sRGB
//! 8-bit, decoded to linear), an EXR and TGAs (uncompressed and RLE, both
//! origins; linear by default, as pbrt-v4) written here, pbrt-v4's lookup
//! conventions (t flipped, texel centres at (i + ½)/W, bilinear, wrap,
//! uscale/udelta, scale, invert), uv from `trianglemesh` and `plymesh`,
//! the refusals, and a furnace-like render check: a texture of constant
//! value renders bit-identically to the constant reflectance (the lookup
//! is exact for equal texels), and changing one texel changes the image
//! (the texture is really looked up). Textures sample nothing (the diffuse
//! lobe's sampling does not depend on the reflectance), so no χ² test.
//! Deterministic; no statistical level. About a second.

use std::path::{Path, PathBuf};

use mislab::geometry::Ray;
use mislab::image::{write_exr, Image};
use mislab::material::texture::{decode_tga, Encoding};
use mislab::math::Vec3;
use mislab::scene::pbrt::load;
use mislab::scene::Scene;
use mislab::transport::{render, Estimator, RenderSettings};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-tex-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `w × h` 8-bit RGB PNG of `rgb` (row 0 at the top).
fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(rgb).unwrap();
}

fn write_exr_texels(path: &Path, w: u32, h: u32, texels: &[[f32; 3]]) {
    let mut img = Image::new(w, h);
    img.data.copy_from_slice(texels);
    write_exr(path, &img).unwrap();
}

const HEADER: &str = "Film \"rgb\" \"integer xresolution\" [ 16 ] \"integer yresolution\" [ 16 ]\n\
Camera \"perspective\" \"float fov\" [ 40 ]\nWorldBegin\n\
AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 4 4 4 ]\n\
Shape \"trianglemesh\" \"point3 P\" [ 2.5 -2 2  5 -2 2  3.5 2 2 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n";

/// A quad facing the camera at z = 5 (x, y ∈ [−2, 2]) with uv (0,0) at
/// (−2, −2) and (1, 1) at (2, 2).
const QUAD: &str = "Shape \"trianglemesh\" \"point3 P\" [ -2 -2 5  2 -2 5  2 2 5  -2 2 5 ]\n\
 \"integer indices\" [ 0 1 2 0 2 3 ] \"point2 uv\" [ 0 0 1 0 1 1 0 1 ]\n";

fn scene(dir: &Path, text: &str) -> anyhow::Result<Scene> {
    let p = dir.join("scene.pbrt");
    std::fs::write(&p, format!("{HEADER}{text}")).unwrap();
    load(&p)
}

/// The reflectance of the quad's BSDF at the point (x, y, 5), through the
/// scene's own hit → uv → BSDF path (a diffuse BSDF's albedo).
fn reflectance_at(s: &Scene, x: f32, y: f32) -> Vec3 {
    let ray = Ray::new(Vec3::new(x, y, 0.0), Vec3::Z);
    let (hit, _) = s.intersect(&ray).expect("quad hit");
    let m = s.prims[hit.prim as usize].material;
    s.bsdf(m, s.uv_at(&hit)).albedo(Vec3::Z)
}

fn srgb(v: u8) -> f32 {
    Encoding::Srgb.to_linear(v as f32 / 255.0)
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn png_and_exr_textures_load_and_look_up_as_in_pbrt_v4() {
    let d = tmp("load");
    // 2 × 2: top row red-ish, green; bottom row blue, grey 188.
    let px: [[u8; 3]; 4] = [[200, 10, 10], [10, 200, 10], [10, 10, 200], [188, 188, 188]];
    write_png(&d.join("t.png"), 2, 2, &px.concat());
    let lin: Vec<Vec3> = px
        .iter()
        .map(|p| Vec3::new(srgb(p[0]), srgb(p[1]), srgb(p[2])))
        .collect();
    // The sRGB curve: 188 → 0.5029 (not 188/255 = 0.737).
    assert!((srgb(188) - 0.50289).abs() < 1e-4, "{}", srgb(188));
    let s = scene(
        &d,
        &format!(
            "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\"\n\
                  Material \"diffuse\" \"texture reflectance\" \"t\"\n{QUAD}"
        ),
    )
    .unwrap();
    assert!(s.textures.iter().any(Option::is_some));
    // Texel centres: u = (i + ½)/2; v = 0.75 is the image's top row (t flipped).
    let at_uv = |u: f32, v: f32| reflectance_at(&s, 4.0 * u - 2.0, 4.0 * v - 2.0);
    assert!(close(at_uv(0.25, 0.75), lin[0]), "{:?}", at_uv(0.25, 0.75));
    assert!(close(at_uv(0.75, 0.75), lin[1]));
    assert!(close(at_uv(0.25, 0.25), lin[2]));
    assert!(close(at_uv(0.75, 0.25), lin[3]));
    // Bilinear: the centre is the mean of the four.
    let mean = (lin[0] + lin[1] + lin[2] + lin[3]) / 4.0;
    assert!(
        close(at_uv(0.5, 0.5), mean),
        "{:?} {mean:?}",
        at_uv(0.5, 0.5)
    );
    // Half-way between two texel centres of a row.
    assert!(close(at_uv(0.5, 0.75), (lin[0] + lin[1]) / 2.0));

    // EXR: linear; with uscale 2, udelta 0.5, scale 0.5 and invert.
    let ex = [
        [0.1, 0.2, 0.3],
        [0.4, 0.5, 0.6],
        [0.7, 0.8, 0.9],
        [0.25, 0.5, 0.75],
    ];
    write_exr_texels(&d.join("t.exr"), 2, 2, &ex);
    let s = scene(
        &d,
        &format!("Texture \"e\" \"spectrum\" \"imagemap\" \"string filename\" \"t.exr\"\n\
                    \"float scale\" 0.5 \"bool invert\" true \"float uscale\" 2 \"float udelta\" 0.5\n\
                  MakeNamedMaterial \"m\" \"string type\" \"diffuse\" \"texture reflectance\" \"e\"\n\
                  NamedMaterial \"m\"\n{QUAD}"),
    )
    .unwrap();
    // u = 0.125: s = 2·0.125 + 0.5 = 0.75 → column 1; v = 0.25 → bottom row.
    let got = reflectance_at(&s, 4.0 * 0.125 - 2.0, 4.0 * 0.25 - 2.0);
    let want = Vec3::ONE - Vec3::from_array(ex[3]) * 0.5;
    assert!(close(got, want), "{got:?} {want:?}");
    // Repeat wrap: u = 0.625 gives s = 1.75 ≡ 0.75, the same texel.
    let got = reflectance_at(&s, 4.0 * 0.625 - 2.0, 4.0 * 0.25 - 2.0);
    assert!(close(got, want), "repeat: {got:?}");
    // The reflectance is clamped to [0, 1] (pbrt-v4's diffuse material):
    // texel (0.7, 0.8, 0.9) × 2 → (1, 1, 1).
    let s = scene(
        &d,
        &format!("Texture \"e\" \"spectrum\" \"imagemap\" \"string filename\" \"t.exr\" \"float scale\" 2\n\
                  Material \"diffuse\" \"texture reflectance\" \"e\"\n{QUAD}"),
    )
    .unwrap();
    let got = reflectance_at(&s, 4.0 * 0.25 - 2.0, 4.0 * 0.25 - 2.0);
    assert!(close(got, Vec3::ONE), "clamp: {got:?}");
}

#[test]
fn plymesh_uv_default_uv_and_refusals() {
    let d = tmp("ply");
    write_exr_texels(&d.join("t.exr"), 2, 1, &[[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]]);
    // An ASCII PLY quad with u, v: u = 1 on the left (x = −2), 0 on the right.
    let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
               property float u\nproperty float v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n\
               -2 -2 5 1 0\n2 -2 5 0 0\n2 2 5 0 1\n-2 2 5 1 1\n3 0 1 2\n3 0 2 3\n";
    std::fs::write(d.join("q.ply"), ply).unwrap();
    let tex = "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.exr\" \"string wrap\" \"clamp\"\n\
               Material \"diffuse\" \"texture reflectance\" \"t\"\n";
    let s = scene(
        &d,
        &format!("{tex}Shape \"plymesh\" \"string filename\" \"q.ply\"\n"),
    )
    .unwrap();
    // x = −1.5 → u = 0.875 → the right texel (0.8); x = 1.5 → u = 0.125 → 0.2.
    assert!(close(reflectance_at(&s, -1.5, 0.0), Vec3::splat(0.8)));
    assert!(close(reflectance_at(&s, 1.5, 0.0), Vec3::splat(0.2)));
    // Without uv: pbrt-v4's default per triangle (0,0), (1,0), (1,1): the
    // first triangle's vertex 0 (x = −2, y = −2) has u = 0.
    let noruv = "Shape \"trianglemesh\" \"point3 P\" [ -2 -2 5  2 -2 5  2 2 5 ] \"integer indices\" [ 0 1 2 ]\n";
    let s = scene(&d, &format!("{tex}{noruv}")).unwrap();
    assert!(close(reflectance_at(&s, -1.9, -1.95), Vec3::splat(0.2)));
    assert!(close(reflectance_at(&s, 1.9, 1.8), Vec3::splat(0.8)));

    let err = |text: &str| match scene(&d, text) {
        Ok(_) => panic!("expected an error: {text}"),
        Err(e) => format!("{e:#}"),
    };
    // Line numbers: HEADER has 7 lines, so the text starts at line 8.
    let e = err(&format!("{tex}Shape \"sphere\" \"float radius\" 0.5\n"));
    assert!(e.contains("scene.pbrt:10:1") && e.contains("sphere"), "{e}");
    let e = err("Material \"diffuse\" \"texture reflectance\" \"nope\"\nShape \"sphere\"\n");
    assert!(
        e.contains("scene.pbrt:8:20") && e.contains("unknown texture"),
        "{e}"
    );
    let e = err(&format!("Texture \"c\" \"spectrum\" \"checkerboard\"\nMaterial \"diffuse\" \"texture reflectance\" \"c\"\n{QUAD}"));
    assert!(
        e.contains("scene.pbrt:8:1") && e.contains("checkerboard"),
        "{e}"
    );
    let e = err(&format!("{tex}Material \"conductor\" \"texture roughness\" \"t\" \"rgb eta\" [1 1 1] \"rgb k\" [1 1 1]\n{QUAD}"));
    assert!(
        e.contains("only the reflectance of a diffuse or coateddiffuse"),
        "{e}"
    );
    let e = err(&format!(
        "Texture \"m\" \"spectrum\" \"imagemap\" \"string filename\" \"missing.png\"\n\
                          Material \"diffuse\" \"texture reflectance\" \"m\"\n{QUAD}"
    ));
    assert!(
        e.contains("scene.pbrt:8:1") && e.contains("missing.png"),
        "{e}"
    );
    // Defined but unused: loads.
    scene(
        &d,
        &format!("Texture \"c\" \"spectrum\" \"checkerboard\"\n{QUAD}"),
    )
    .unwrap();
}

/// The furnace-like check: a texture of constant value 0.5 renders
/// bit-identically to `rgb reflectance` 0.5 (BDPT, balance heuristic,
/// every strategy); one texel changed changes the image. `rest` are the
/// material's other parameters.
fn constant_texture_check(material: &str, rest: &str, name: &str) {
    let d = tmp(name);
    let render_of = |s: &Scene| {
        let est = Estimator::parse("balance").unwrap();
        let out = render(s, &est, &RenderSettings::new(4, 5, 11), &|_| {});
        assert_eq!(out.nonfinite, 0);
        out.image
    };
    let constant = scene(
        &d,
        &format!("Material \"{material}\" \"rgb reflectance\" [ 0.5 0.5 0.5 ] {rest}\n{QUAD}"),
    )
    .unwrap();
    let want = render_of(&constant);
    assert!(want.mean()[0] > 0.0);
    let tex = |file: &str, texels: &[[f32; 3]]| {
        write_exr_texels(&d.join(file), 2, 2, texels);
        scene(
            &d,
            &format!(
                "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"{file}\"\n\
                      Material \"{material}\" \"texture reflectance\" \"t\" {rest}\n{QUAD}"
            ),
        )
        .unwrap()
    };
    let half = [[0.5f32; 3]; 4];
    let got = render_of(&tex("c.exr", &half));
    assert!(
        got.data == want.data,
        "{material}: constant texture differs from constant reflectance"
    );
    let mut one = half;
    one[0] = [0.9, 0.5, 0.5];
    let other = render_of(&tex("o.exr", &one));
    assert!(
        other.data != want.data,
        "{material}: a changed texel did not change the image"
    );
    assert!(other.mean()[0] > want.mean()[0]);
}

#[test]
fn constant_texture_renders_identically_to_constant_reflectance() {
    constant_texture_check("diffuse", "", "furnace");
}

/// The same for `coateddiffuse`'s two-lobe stand-in: the textured base
/// reflectance gives the same BSDF (f, pdf, sampling) per vertex as the
/// constant one; the coat's parameters stay constants, a texture on them
/// is refused with the line, and the approximation warning is kept.
#[test]
fn coated_diffuse_takes_a_texture_reflectance() {
    constant_texture_check(
        "coateddiffuse",
        "\"float roughness\" 0.2 \"float eta\" 1.4",
        "coated",
    );
    let d = tmp("coated-refusals");
    // Looked up per point, not the texture's mean: a 2 × 1 texture (0.2
    // left, 0.8 right, clamped) gives at each point the albedo of the
    // constant coated material of that texel's reflectance.
    write_exr_texels(&d.join("lr.exr"), 2, 1, &[[0.2; 3], [0.8; 3]]);
    let albedo_at = |s: &Scene, x: f32| {
        let ray = Ray::new(Vec3::new(x, 0.0, 0.0), Vec3::Z);
        let (hit, _) = s.intersect(&ray).expect("quad hit");
        let m = s.prims[hit.prim as usize].material;
        s.bsdf(m, s.uv_at(&hit))
            .albedo(Vec3::new(0.3, 0.0, 0.954).normalize())
    };
    let textured = scene(
        &d,
        &format!("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"lr.exr\" \"string wrap\" \"clamp\"\n\
                  Material \"coateddiffuse\" \"texture reflectance\" \"t\" \"float roughness\" 0.2\n{QUAD}"),
    )
    .unwrap();
    for (x, r) in [(-1.5f32, 0.2f32), (1.5, 0.8)] {
        let constant = scene(
            &d,
            &format!("Material \"coateddiffuse\" \"rgb reflectance\" [ {r} {r} {r} ] \"float roughness\" 0.2\n{QUAD}"),
        )
        .unwrap();
        let (got, want) = (albedo_at(&textured, x), albedo_at(&constant, x));
        assert!(
            got == want,
            "coated texture at x = {x}: albedo {got:?}, constant {r}: {want:?}"
        );
    }
    assert!(albedo_at(&textured, 1.5).x > albedo_at(&textured, -1.5).x);
    write_exr_texels(&d.join("t.exr"), 1, 1, &[[0.5, 0.5, 0.5]]);
    let tex = "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.exr\"\n";
    let s = scene(
        &d,
        &format!("{tex}Material \"coateddiffuse\" \"texture reflectance\" \"t\"\n{QUAD}"),
    )
    .unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("scene.pbrt:9:1") && w.contains("coateddiffuse approximated")),
        "{:?}",
        s.warnings
    );
    match scene(
        &d,
        &format!("{tex}Material \"coateddiffuse\" \"texture roughness\" \"t\"\n{QUAD}"),
    ) {
        Ok(_) => panic!("a texture-valued coat roughness must be refused"),
        Err(e) => {
            let e = format!("{e:#}");
            assert!(
                e.contains("scene.pbrt:9:") && e.contains("texture roughness"),
                "{e}"
            );
        }
    }
}

/// A TGA header for a `w × h` image of type `ty`, `depth` bits, with the
/// descriptor byte `desc` (0x20: top-left origin).
fn tga_header(ty: u8, w: u16, h: u16, depth: u8, desc: u8) -> Vec<u8> {
    let mut v = vec![0u8, 0, ty, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    v.extend_from_slice(&w.to_le_bytes());
    v.extend_from_slice(&h.to_le_bytes());
    v.extend_from_slice(&[depth, desc]);
    v
}

#[test]
fn tga_textures_decode_uncompressed_and_rle() {
    // 2 × 2, bottom-left origin, uncompressed BGR: the file's first row
    // (red, green) is the image's bottom row; the top row is blue, grey.
    let mut raw = tga_header(2, 2, 2, 24, 0);
    raw.extend_from_slice(&[0, 0, 255, 0, 255, 0, /* top: */ 255, 0, 0, 51, 51, 51]);
    let (w, h, t) = decode_tga(&raw, Encoding::Linear).unwrap();
    assert_eq!((w, h), (2, 2));
    let c = |r: f32, g: f32, b: f32| Vec3::new(r, g, b);
    assert_eq!(
        t,
        vec![
            c(0.0, 0.0, 1.0),
            c(0.2, 0.2, 0.2),
            c(1.0, 0.0, 0.0),
            c(0.0, 1.0, 0.0)
        ]
    );
    // The same image, top-left origin, RLE BGRA: a run of 2 then 2 raw.
    let mut rle = tga_header(10, 2, 2, 32, 0x20 | 8);
    rle.extend_from_slice(&[0x81, 255, 0, 0, 9, 0x01, 0, 0, 255, 9, 51, 51, 51, 9]);
    let (_, _, t) = decode_tga(&rle, Encoding::Linear).unwrap();
    assert_eq!(
        t,
        vec![
            c(0.0, 0.0, 1.0),
            c(0.0, 0.0, 1.0),
            c(1.0, 0.0, 0.0),
            c(0.2, 0.2, 0.2)
        ]
    );
    // Grey RLE, sRGB-decoded when asked.
    let mut g = tga_header(11, 1, 2, 8, 0x20);
    g.extend_from_slice(&[0x81, 188]);
    let (_, _, t) = decode_tga(&g, Encoding::Srgb).unwrap();
    assert!((t[1].x - srgb(188)).abs() < 1e-7 && t[0] == t[1]);
    // Malformed: truncated data, colour-mapped, 16-bit.
    assert!(decode_tga(&raw[..raw.len() - 1], Encoding::Linear).is_err());
    assert!(decode_tga(&tga_header(1, 2, 2, 8, 0), Encoding::Linear).is_err());
    assert!(decode_tga(&tga_header(2, 2, 2, 16, 0), Encoding::Linear).is_err());
    // Through the loader: linear by default (pbrt-v4: sRGB only for PNG).
    let d = tmp("tga");
    std::fs::write(d.join("t.tga"), &raw).unwrap();
    let s = scene(
        &d,
        &format!("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.tga\" \"string filter\" \"trilinear\"\n\
                  Material \"diffuse\" \"texture reflectance\" \"t\"\n{QUAD}"),
    )
    .unwrap();
    // u = 0.75, v = 0.75: the top-right texel, 51/255 = 0.2 linear.
    let got = reflectance_at(&s, 1.0, 1.0);
    assert!(close(got, Vec3::splat(0.2)), "{got:?}");
    assert!(
        s.warnings.iter().any(|w| w.contains("trilinear")),
        "{:?}",
        s.warnings
    );
}
