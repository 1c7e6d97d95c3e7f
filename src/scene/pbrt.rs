//! Loader for the subset of the pbrt-v4 scene format used by the scenes in
//! `shared/scenes` (issue 7).

use std::path::Path;

use anyhow::Result;

use super::Scene;

pub fn load(path: &Path) -> Result<Scene> {
    anyhow::bail!("pbrt-v4 loader not implemented yet: {}", path.display())
}
