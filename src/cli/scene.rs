//! Resolving the `--scene` argument: a built-in name (`BUILTIN_SCENES`) or
//! a scene file (`.pbrt` → the pbrt-v4 loader), found as given or under
//! `MISLAB_SCENES` (`scene::pbrt::resolve_scene_path`).

use std::path::Path;

use anyhow::{bail, Context, Result};
use mislab::scene::builtin::{builtin, BUILTIN_SCENES};
use mislab::scene::{pbrt, Scene};

/// What a `--scene` string refers to.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSpec {
    Builtin(String),
    Pbrt(std::path::PathBuf),
}

/// The comma-separated names of the built-in scenes.
pub fn builtin_names() -> String {
    BUILTIN_SCENES
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Classifies `spec` without loading anything. Built-in names win over
/// files of the same name; a file must exist and end in `.pbrt`.
pub fn classify(spec: &str) -> Result<SceneSpec> {
    if BUILTIN_SCENES.iter().any(|(n, _)| *n == spec) {
        return Ok(SceneSpec::Builtin(spec.to_string()));
    }
    let resolved = pbrt::resolve_scene_path(spec, None);
    let path: &Path = &resolved;
    let is_pbrt = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pbrt"));
    if is_pbrt {
        if !path.is_file() {
            bail!(
                "scene file {} does not exist (or is not a file)",
                path.display()
            );
        }
        return Ok(SceneSpec::Pbrt(path.to_path_buf()));
    }
    if path.is_file() {
        bail!(
            "unsupported scene file {}: only pbrt-v4 files (*.pbrt) are read",
            path.display()
        );
    }
    // a usage error (exit code 2): the name is wrong, no file is involved
    Err(super::output::usage(format!(
        "unknown scene '{spec}': not a built-in scene ({}) nor a .pbrt file",
        builtin_names()
    )))
}

/// Loads the scene `spec` refers to.
pub fn resolve(spec: &str) -> Result<Scene> {
    match classify(spec)? {
        SceneSpec::Builtin(name) => {
            builtin(&name).with_context(|| format!("building built-in scene '{name}'"))
        }
        SceneSpec::Pbrt(path) => {
            pbrt::load(&path).with_context(|| format!("loading scene file {}", path.display()))
        }
    }
}
