//! Built-in scenes, defined in code from published numbers so that a fresh
//! checkout renders without any file: `furnace`, `cornell`, `veach-mis`,
//! `smallvcm-mirror`, `mirror-caustic`.

use anyhow::Result;

use super::Scene;

/// (name, one-line description) of every built-in scene.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    (
        "furnace",
        "closed diffuse sphere, albedo a, emission Le, camera inside: radiance exactly Le/(1-a)",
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
];

/// Builds a built-in scene by name; unknown names list the valid ones.
pub fn builtin(name: &str) -> Result<Scene> {
    let _ = name;
    todo!("scenes helper")
}
