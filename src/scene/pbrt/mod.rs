//! Loader for the subset of the pbrt-v4 scene format used by the scenes in
//! `shared/scenes`, written for mislab: `lexer` (tokens with
//! file:line:column), `parser` (directives and typed parameters), `ply`
//! (PLY meshes), `materials` (pbrt materials → BSDFs), `named_spectra`
//! (pbrt-v4's measured η, k tables), `spectral` (a spectrum → linear
//! sRGB) and `build` (the
//! graphics state machine; its module doc lists the pbrt-v4 conventions
//! that matter for agreement with pbrt).
//!
//! Supported: `Film "rgb"` (resolution), `Camera "perspective"` (fov,
//! lensradius, focaldistance), `Transform`, `LookAt`, `Translate`, `Scale`,
//! `Rotate`, `ConcatTransform`, `Identity`, `CoordinateSystem`,
//! `CoordSysTransform`, `ReverseOrientation`, `AttributeBegin/End`,
//! `TransformBegin/End`, `Integrator` (maxdepth), `Sampler`
//! (pixelsamples), `MakeNamedMaterial` / `NamedMaterial` / `Material`
//! (`diffuse`, `conductor` with rgb, named or tabulated `eta`/`k`,
//! `dielectric` smooth or rough,
//! `diffusetransmission`, `coateddiffuse` approximated by an analytic
//! two-lobe BSDF with a warning; refused with the reason:
//! `coatedconductor`), `Texture "spectrum" "imagemap"` (PNG, EXR) as a
//! diffuse reflectance (other textures are refused when used), `AreaLightSource "diffuse"`,
//! `LightSource "point"` and `"spot"` (`lights`; the other light sources
//! are refused with the reason),
//! `Shape` `"trianglemesh"`, `"plymesh"`, `"sphere"`, `Include`, `Import`,
//! comments. Directives and parameters that do not change the image are
//! ignored with a warning naming them and their line (in
//! `Scene::warnings`); anything whose omission would change the image
//! (other lights, shapes, materials, textures used by a material, media,
//! instancing, ...) is an error naming file, line and column. README.md's
//! pbrt-v4 section has the table of every directive.

pub mod build;
mod finish;
pub mod lexer;
mod lights;
pub mod materials;
pub mod named_spectra;
pub mod parser;
pub mod ply;
mod shapes;
pub mod spectral;
mod textures;

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::Scene;

/// Loads a pbrt-v4 scene file.
pub fn load(path: &Path) -> Result<Scene> {
    let mut loader = build::Loader::new(&build::scene_name(path));
    loader.run_file(path)?;
    loader.finish()
}

/// The shared scenes directory: `$MISLAB_SCENES` when set, otherwise the
/// first `shared/scenes` found beside the crate root or one of its
/// ancestors (`../shared/scenes` for a checkout next to `shared/`).
pub fn scenes_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("MISLAB_SCENES") {
        return Some(PathBuf::from(d));
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .skip(1)
        .map(|a| a.join("shared/scenes"))
        .find(|p| p.is_dir())
}

/// Resolves a path named in a scene spec: absolute paths as they are;
/// relative ones against `base` (the directory of the including file, or
/// the current directory), and, when nothing exists there, under
/// [`scenes_dir`]. Returns the first candidate when none exists, so that
/// the error names the expected place.
pub fn resolve_scene_path(p: &str, base: Option<&Path>) -> PathBuf {
    let path = Path::new(p);
    if path.is_absolute() {
        return path.to_path_buf();
    }
    let first = match base {
        Some(b) => b.join(path),
        None => path.to_path_buf(),
    };
    if first.exists() {
        return first;
    }
    if let Some(d) = scenes_dir() {
        let c = d.join(path);
        if c.exists() {
            return c;
        }
    }
    first
}
