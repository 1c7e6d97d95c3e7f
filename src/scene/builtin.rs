//! Built-in scenes, defined in code from published numbers so that a fresh
//! checkout renders without any file: `furnace`, `point-furnace`, `cornell`,
//! `veach-mis`, `smallvcm-mirror`, `mirror-caustic` (each scene's doc names
//! its source), and the test fixture `material-zoo` (`super::zoo`).
//!
//! Conventions: world space is right-handed; every opaque material is
//! two-sided (see `material`); emitters are one-sided (emitting on the side
//! of the geometric normal: the triangle's winding normal, the sphere's
//! outward normal) unless stated otherwise.
//!
//! Choices the published numbers leave open, documented here:
//! - `veach-mis` plates: diffuse (0.07, 0.09, 0.13) plus a normalized
//!   modified-Phong lobe with exponent n = 2/α² − 2 (the Beckmann-to-Phong
//!   correspondence) and reflectance [`VEACH_GLOSSY_REFLECTANCE`] = 0.25
//!   grey. Phong rather than a Beckmann conductor because the glossy lobe S
//!   of the lecture is modified Phong, its sampling is exact (so the
//!   lecture's P_j = albedo continuation keeps the throughput constant),
//!   and the scene's published numbers give no conductor eta/k (the pbrt-v4 copy
//!   in `shared/scenes/veach-mis` is a different layout and is loaded with
//!   its own conductors by the pbrt loader). 0.25 keeps the highlights
//!   clearly visible while diffuse + glossy albedo stays < 0.4.
//! - `veach-mis` floor (y = −4.14615) spans x ∈ [−10, 10], z ∈ [−2, 18]
//!   (it meets the back wall and reaches behind the camera); the back wall
//!   (z = −2) spans x ∈ [−10, 10], y ∈ [−4.14615, 15.85385]. Both 20 × 20.
//! - SmallVCM's light box: its top face lies in the ceiling plane and is
//!   omitted; the four 0.02-high sides and the emitting bottom face are
//!   white diffuse 0.803922.

use anyhow::{bail, Result};

use super::{Emission, Scene, SceneBuilder, SceneDefaults};
use crate::camera::Camera;
use crate::material::{Bsdf, Dielectric, Diffuse, Mirror, Phong, Sum};
use crate::math::{Rgb, Vec3};

pub use super::env_furnace::{
    env_furnace_closed_form, env_furnace_with, EnvFurnace, ENV_FURNACE_ALBEDO, ENV_FURNACE_L,
};
pub use super::point_furnace::{
    point_furnace_closed_form, point_furnace_with, DeltaFurnace, POINT_FURNACE_I,
};

/// (name, one-line description) of every built-in scene.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    (
        "furnace",
        "closed diffuse sphere, albedo a, emission Le, camera inside: radiance exactly Le/(1-a)",
    ),
    (
        "point-furnace",
        "closed diffuse sphere, albedo a, a point light of intensity I at its centre: radiance exactly a*I/(pi*R^2*(1-a))",
    ),
    (
        "env-furnace",
        "diffuse quad of albedo a filling half the film under a constant environment L: pixels exactly L or a*L",
    ),
    (
        "cornell",
        "the Cornell box of shared/scenes/cornell-box (Bitterli), numbers copied into code",
    ),
    (
        "veach-mis",
        "Veach & Guibas 1995 MIS scene: four glossy plates, four spherical lights of equal power",
    ),
    (
        "smallvcm-mirror",
        "SmallVCM scene 1: box, glossy floor, large mirror sphere, ceiling light",
    ),
    (
        "mirror-caustic",
        "SmallVCM box with a mirror sphere and a glass sphere (caustics)",
    ),
    (
        "material-zoo",
        "closed box with every other material: GGX/Beckmann conductors, rough glass, diffuse transmission, a Sum, a texture",
    ),
];

/// Albedo a of the furnace's sphere (grey).
pub const FURNACE_ALBEDO: f32 = 0.5;
/// Emitted radiance Le of the furnace's sphere (grey, both faces).
pub const FURNACE_LE: f32 = 1.0;
/// Radius of the furnace sphere (centred at the origin).
pub const FURNACE_RADIUS: f32 = 1.0;
/// Reflectance of the glossy (Phong) lobe of the `veach-mis` plates.
pub const VEACH_GLOSSY_REFLECTANCE: f32 = 0.25;
/// Beckmann roughness α of the four `veach-mis` plates (back to front).
pub const VEACH_ROUGHNESS: [f32; 4] = [0.005, 0.02, 0.05, 0.1];

/// Builds a built-in scene by name; unknown names list the valid ones.
pub fn builtin(name: &str) -> Result<Scene> {
    match name {
        "furnace" => furnace_with(FURNACE_ALBEDO, FURNACE_LE, 0.0),
        "point-furnace" => point_furnace_with(FURNACE_ALBEDO, POINT_FURNACE_I, None, 0.0, 0.0),
        "env-furnace" => env_furnace_with(ENV_FURNACE_ALBEDO, Rgb::splat(ENV_FURNACE_L), 16, 0.1),
        "cornell" => cornell(),
        "veach-mis" => veach_mis(),
        "smallvcm-mirror" => smallvcm(SmallVcmVariant::Mirror),
        "mirror-caustic" => smallvcm(SmallVcmVariant::Caustic),
        "material-zoo" => super::zoo::material_zoo(),
        _ => {
            let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
            bail!(
                "unknown built-in scene '{name}'; valid names: {}",
                names.join(", ")
            )
        }
    }
}

/// Is `name` one of the built-in scenes?
pub fn is_builtin(name: &str) -> bool {
    BUILTIN_SCENES.iter().any(|(n, _)| *n == name)
}

fn grey(v: f32) -> Rgb {
    Rgb::splat(v)
}

fn diffuse(b: &mut SceneBuilder, name: &str, rgb: Rgb) -> u32 {
    b.material(name, Box::new(Diffuse::new(rgb)))
}

/// The furnace: a closed sphere of radius 1 at the origin, diffuse albedo
/// `albedo` and two-sided emission `le` (the camera is inside, so the inner
/// face both reflects and emits), camera at the centre looking along −z
/// (fov 60°, 32 × 32, focus distance 0.5, `lens_radius` < 0.5 allowed for
/// the thin-lens strategies C_{i,−1}).
///
/// Closed forms: a path of n vertices contributes Le·a^(n−2),
/// and the radiance of every pixel is Le / (1 − a) (unbounded length).
pub fn furnace_with(albedo: f32, le: f32, lens_radius: f32) -> Result<Scene> {
    if !(0.0..1.0).contains(&albedo) {
        bail!("furnace albedo must lie in [0, 1), got {albedo}");
    }
    if !(le > 0.0 && le.is_finite()) {
        bail!("furnace emission must be positive and finite, got {le}");
    }
    if !(0.0..0.5).contains(&lens_radius) {
        bail!("furnace lens radius must lie in [0, 0.5), got {lens_radius}");
    }
    let mut b = SceneBuilder::new("furnace");
    let m = diffuse(&mut b, "furnace", grey(albedo));
    b.sphere(
        Vec3::ZERO,
        FURNACE_RADIUS,
        m,
        Some(Emission {
            radiance: grey(le),
            two_sided: true,
        }),
    );
    let camera = Camera::look_at(
        Vec3::ZERO,
        -Vec3::Z,
        Vec3::Y,
        60.0,
        32,
        32,
        lens_radius,
        0.5,
    );
    let mut scene = b.build(
        camera,
        SceneDefaults {
            max_vertices: 8,
            spp: 16,
        },
    )?;
    scene.analytic = Some(super::Furnace {
        le: le as f64,
        albedo: albedo as f64,
    });
    Ok(scene)
}

/// Positions and indices of the Cornell box's two blocks, copied from
/// `shared/scenes/cornell-box/scene-v4.pbrt` (world space, no transform).
const SHORT_BOX: [[f32; 3]; 24] = [
    [-0.0460751, 0.6, 0.573007],
    [-0.0460751, -2.98023e-8, 0.573007],
    [0.124253, 0.0, 0.00310463],
    [0.124253, 0.6, 0.00310463],
    [0.533009, 0.0, 0.746079],
    [0.533009, 0.6, 0.746079],
    [0.703337, 0.6, 0.176177],
    [0.703337, 2.98023e-8, 0.176177],
    [0.533009, 0.6, 0.746079],
    [-0.0460751, 0.6, 0.573007],
    [0.124253, 0.6, 0.00310463],
    [0.703337, 0.6, 0.176177],
    [0.703337, 2.98023e-8, 0.176177],
    [0.124253, 0.0, 0.00310463],
    [-0.0460751, -2.98023e-8, 0.573007],
    [0.533009, 0.0, 0.746079],
    [0.533009, 0.0, 0.746079],
    [-0.0460751, -2.98023e-8, 0.573007],
    [-0.0460751, 0.6, 0.573007],
    [0.533009, 0.6, 0.746079],
    [0.703337, 0.6, 0.176177],
    [0.124253, 0.6, 0.00310463],
    [0.124253, 0.0, 0.00310463],
    [0.703337, 2.98023e-8, 0.176177],
];
const TALL_BOX: [[f32; 3]; 24] = [
    [-0.720444, 1.2, -0.473882],
    [-0.720444, 0.0, -0.473882],
    [-0.146892, 0.0, -0.673479],
    [-0.146892, 1.2, -0.673479],
    [-0.523986, 0.0, 0.0906493],
    [-0.523986, 1.2, 0.0906492],
    [0.0495656, 1.2, -0.108948],
    [0.0495656, 0.0, -0.108948],
    [-0.523986, 1.2, 0.0906492],
    [-0.720444, 1.2, -0.473882],
    [-0.146892, 1.2, -0.673479],
    [0.0495656, 1.2, -0.108948],
    [0.0495656, 0.0, -0.108948],
    [-0.146892, 0.0, -0.673479],
    [-0.720444, 0.0, -0.473882],
    [-0.523986, 0.0, 0.0906493],
    [-0.523986, 0.0, 0.0906493],
    [-0.720444, 0.0, -0.473882],
    [-0.720444, 1.2, -0.473882],
    [-0.523986, 1.2, 0.0906492],
    [0.0495656, 1.2, -0.108948],
    [-0.146892, 1.2, -0.673479],
    [-0.146892, 0.0, -0.673479],
    [0.0495656, 0.0, -0.108948],
];
const BOX_INDICES: [u32; 36] = [
    0, 2, 1, 0, 3, 2, 4, 6, 5, 4, 7, 6, 8, 10, 9, 8, 11, 10, 12, 14, 13, 12, 15, 14, 16, 18, 17,
    16, 19, 18, 20, 22, 21, 20, 23, 22,
];

/// Red of the Cornell box's left wall (x = −1).
pub const CORNELL_LEFT: [f32; 3] = [0.63, 0.065, 0.05];
/// Green of the Cornell box's right wall (x = +1).
pub const CORNELL_RIGHT: [f32; 3] = [0.14, 0.45, 0.091];
/// Radiance of the Cornell box's light.
pub const CORNELL_LIGHT: [f32; 3] = [17.0, 12.0, 4.0];

fn v(p: [f32; 3]) -> Vec3 {
    Vec3::from_array(p)
}

/// The Cornell box of `shared/scenes/cornell-box/scene-v4.pbrt`: box
/// [−1, 1] × [0, 2] × [−1, 1] open towards +z, the light a one-sided
/// downward quad at y = 1.98 with radiance (17, 12, 4), the pbrt camera
/// `Transform` (world-to-camera diag(1, 1, −1) with translation
/// (0, −1, 6.8)) inverted: position (0, 1, 6.8), right +x, up +y, forward
/// −z; fov 19.5° (square image).
fn cornell() -> Result<Scene> {
    let mut b = SceneBuilder::new("cornell");
    let white = Rgb::new(0.725, 0.71, 0.68);
    let floor = diffuse(&mut b, "Floor", white);
    let ceiling = diffuse(&mut b, "Ceiling", white);
    let back = diffuse(&mut b, "BackWall", white);
    let right = diffuse(&mut b, "RightWall", v(CORNELL_RIGHT));
    let left = diffuse(&mut b, "LeftWall", v(CORNELL_LEFT));
    let short = diffuse(&mut b, "ShortBox", white);
    let tall = diffuse(&mut b, "TallBox", white);
    let light = diffuse(&mut b, "Light", Rgb::ZERO);
    // The walls, vertex order as in the file (indices 0 1 2, 0 2 3).
    let e = 1.74846e-7;
    b.quad(
        Vec3::new(-1.0, e, -1.0),
        Vec3::new(-1.0, e, 1.0),
        Vec3::new(1.0, -e, 1.0),
        Vec3::new(1.0, -e, -1.0),
        floor,
        None,
    );
    b.quad(
        Vec3::new(1.0, 2.0, 1.0),
        Vec3::new(-1.0, 2.0, 1.0),
        Vec3::new(-1.0, 2.0, -1.0),
        Vec3::new(1.0, 2.0, -1.0),
        ceiling,
        None,
    );
    b.quad(
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(-1.0, 2.0, -1.0),
        Vec3::new(1.0, 2.0, -1.0),
        Vec3::new(1.0, 0.0, -1.0),
        back,
        None,
    );
    b.quad(
        Vec3::new(1.0, 0.0, -1.0),
        Vec3::new(1.0, 2.0, -1.0),
        Vec3::new(1.0, 2.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        right,
        None,
    );
    b.quad(
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(-1.0, 2.0, 1.0),
        Vec3::new(-1.0, 2.0, -1.0),
        Vec3::new(-1.0, 0.0, -1.0),
        left,
        None,
    );
    b.mesh(&SHORT_BOX.map(v), &BOX_INDICES, None, short, None)?;
    b.mesh(&TALL_BOX.map(v), &BOX_INDICES, None, tall, None)?;
    // Winding (−0.24,·,−0.22) → (0.23,·,−0.22) → (0.23,·,0.16) faces −y,
    // as the file's normals do: a one-sided emitter facing down.
    let emission = Emission {
        radiance: v(CORNELL_LIGHT),
        two_sided: false,
    };
    b.quad(
        Vec3::new(-0.24, 1.98, -0.22),
        Vec3::new(0.23, 1.98, -0.22),
        Vec3::new(0.23, 1.98, 0.16),
        Vec3::new(-0.24, 1.98, 0.16),
        light,
        Some(emission),
    );
    let camera = Camera::from_frame(
        Vec3::new(0.0, 1.0, 6.8),
        Vec3::X,
        Vec3::Y,
        -Vec3::Z,
        19.5,
        256,
        256,
        0.0,
        1.0,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 9,
            spp: 16,
        },
    )
}

/// The Veach & Guibas MIS scene with the layout of Mitsuba's `veach_mis`
/// (material choices in the module doc).
fn veach_mis() -> Result<Scene> {
    let mut b = SceneBuilder::new("veach-mis");
    let centres = [
        [0.0, -2.3951, -0.1351],
        [0.0, -3.0634, 0.9231],
        [0.0, -3.5824, 2.2231],
        [0.0, -3.9084, 3.5745],
    ];
    let normals = [
        [0.0, 0.7824, 0.6228],
        [0.0, 0.8932, 0.4497],
        [0.0, 0.9548, 0.2972],
        [0.0, 0.9845, 0.1755],
    ];
    for k in 0..4 {
        let alpha = VEACH_ROUGHNESS[k];
        let exponent = 2.0 / (alpha * alpha) - 2.0;
        let lobes: Vec<Box<dyn Bsdf>> = vec![
            Box::new(Diffuse::new(Rgb::new(0.07, 0.09, 0.13))),
            Box::new(Phong::new(grey(VEACH_GLOSSY_REFLECTANCE), exponent)),
        ];
        let m = b.material(&format!("plate{k}"), Box::new(Sum::new(lobes)));
        let c = v(centres[k]);
        let n = v(normals[k]).normalize();
        // In-plane direction across the plate (unit, ⊥ x and n).
        let d = Vec3::new(0.0, n.z, -n.y);
        let (x, h) = (Vec3::X * 4.0, d * 0.5);
        b.quad(c - x - h, c + x - h, c + x + h, c - x + h, m, None);
    }
    let black = diffuse(&mut b, "light", Rgb::ZERO);
    let lights = [
        (-3.75, 0.03333, 901.803),
        (-1.25, 0.1, 100.0),
        (1.25, 0.3, 11.1111),
        (3.75, 0.9, 1.23457),
    ];
    for (x, r, l) in lights {
        b.sphere(
            Vec3::new(x, 0.0, 0.0),
            r,
            black,
            Some(Emission {
                radiance: grey(l),
                two_sided: false,
            }),
        );
    }
    b.sphere(
        Vec3::new(10.0, 10.0, 4.0),
        0.5,
        black,
        Some(Emission {
            radiance: grey(800.0),
            two_sided: false,
        }),
    );
    let wall = diffuse(&mut b, "floor-and-wall", grey(0.4));
    let (y0, y1) = (-4.14615, -4.14615 + 20.0);
    b.quad(
        Vec3::new(-10.0, y0, -2.0),
        Vec3::new(10.0, y0, -2.0),
        Vec3::new(10.0, y0, 18.0),
        Vec3::new(-10.0, y0, 18.0),
        wall,
        None,
    );
    b.quad(
        Vec3::new(-10.0, y0, -2.0),
        Vec3::new(-10.0, y1, -2.0),
        Vec3::new(10.0, y1, -2.0),
        Vec3::new(10.0, y0, -2.0),
        wall,
        None,
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, 2.0, 15.0),
        Vec3::new(0.0, -2.0, 2.5),
        Vec3::Y,
        28.0,
        768,
        512,
        0.0,
        1.0,
    );
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 8,
            spp: 16,
        },
    )
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum SmallVcmVariant {
    Mirror,
    Caustic,
}

/// SmallVCM's box: x ∈ [−1.27029, 1.28975], y ∈ [−1.25549, 1.30455],
/// z ∈ [−1.28002, 1.28002] (bounds below).
pub const SMALLVCM_MIN: [f32; 3] = [-1.27029, -1.25549, -1.28002];
pub const SMALLVCM_MAX: [f32; 3] = [1.28975, 1.30455, 1.28002];

/// The SmallVCM box (z up, open towards −y), glossy floor, light box whose
/// bottom face emits downwards, and the variant's spheres. Camera: the
/// pinhole from SmallVCM's forward/up vectors with right = forward × up
/// (right-handed world), fov 45°, 512 × 512, 11 vertices.
fn smallvcm(variant: SmallVcmVariant) -> Result<Scene> {
    let name = match variant {
        SmallVcmVariant::Mirror => "smallvcm-mirror",
        SmallVcmVariant::Caustic => "mirror-caustic",
    };
    let mut b = SceneBuilder::new(name);
    let (lo, hi) = (v(SMALLVCM_MIN), v(SMALLVCM_MAX));
    let corner = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let floor_lobes: Vec<Box<dyn Bsdf>> = vec![
        Box::new(Diffuse::new(grey(0.1))),
        Box::new(Phong::new(grey(0.7), 90.0)),
    ];
    let floor = b.material("floor", Box::new(Sum::new(floor_lobes)));
    let back = diffuse(&mut b, "back", Rgb::new(0.156863, 0.172549, 0.803922));
    let left = diffuse(&mut b, "left", Rgb::new(0.156863, 0.803922, 0.172549));
    let right = diffuse(&mut b, "right", Rgb::new(0.803922, 0.152941, 0.152941));
    let white = diffuse(&mut b, "white", grey(0.803922));
    let (f, t) = (false, true);
    b.quad(
        corner(f, f, f),
        corner(t, f, f),
        corner(t, t, f),
        corner(f, t, f),
        floor,
        None,
    );
    b.quad(
        corner(f, t, f),
        corner(t, t, f),
        corner(t, t, t),
        corner(f, t, t),
        back,
        None,
    );
    b.quad(
        corner(f, f, f),
        corner(f, t, f),
        corner(f, t, t),
        corner(f, f, t),
        left,
        None,
    );
    b.quad(
        corner(t, f, f),
        corner(t, f, t),
        corner(t, t, t),
        corner(t, t, f),
        right,
        None,
    );
    b.quad(
        corner(f, f, t),
        corner(f, t, t),
        corner(t, t, t),
        corner(t, f, t),
        white,
        None,
    );
    // The light box: sides and the emitting bottom face (z = 1.26002).
    let (a, z0, z1) = (0.25, 1.26002, 1.28002);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    for (c0, c1) in [
        ((-a, -a), (a, -a)),
        ((a, -a), (a, a)),
        ((a, a), (-a, a)),
        ((-a, a), (-a, -a)),
    ] {
        b.quad(
            p(c0.0, c0.1, z0),
            p(c1.0, c1.1, z0),
            p(c1.0, c1.1, z1),
            p(c0.0, c0.1, z1),
            white,
            None,
        );
    }
    // Winding (−a,−a) → (−a,a) → (a,a) has normal −z: emits downwards.
    // Radiance 25.03329895614464 as published, rounded to f32.
    let emission = Emission {
        radiance: grey(25.033_299),
        two_sided: false,
    };
    b.quad(
        p(-a, -a, z0),
        p(-a, a, z0),
        p(a, a, z0),
        p(a, -a, z0),
        white,
        Some(emission),
    );
    match variant {
        SmallVcmVariant::Mirror => {
            let m = b.material("mirror", Box::new(Mirror::new(Rgb::ONE)));
            b.sphere(Vec3::new(0.00973, 0.02453, -0.48002), 0.8, m, None);
        }
        SmallVcmVariant::Caustic => {
            let m = b.material("mirror", Box::new(Mirror::new(Rgb::ONE)));
            let g = b.material("glass", Box::new(Dielectric::new(1.6)));
            b.sphere(Vec3::new(-0.53885, 0.02453, -0.78002), 0.5, m, None);
            b.sphere(Vec3::new(0.55831, 0.02453, -0.78002), 0.5, g, None);
        }
    }
    let position = Vec3::new(-0.0439815, -4.12529, 0.222539);
    let forward = Vec3::new(0.00688625, 0.998505, -0.0542161).normalize();
    let up = Vec3::new(3.73896e-4, 0.0542148, 0.998529);
    let right = forward.cross(up).normalize();
    let up = right.cross(forward).normalize();
    let camera = Camera::from_frame(position, right, up, forward, 45.0, 512, 512, 0.0, 1.0);
    b.build(
        camera,
        SceneDefaults {
            max_vertices: 11,
            spp: 16,
        },
    )
}
