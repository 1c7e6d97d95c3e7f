//! The render loop: passes of one eye and one light subpath per pixel,
//! eye-side contributions to their pixel, splats in a fixed order.

use crate::image::Image;
use crate::scene::Scene;

use super::Estimator;

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub spp: u32,
    pub max_vertices: u32,
    pub seed: u64,
    /// Also accumulate every strategy C[i,j] separately.
    pub pyramid: bool,
}

pub struct RenderOutput {
    pub image: Image,
    /// (strategy name like "C[0,1]", unweighted image, weighted image).
    pub pyramid: Vec<(String, Image, Image)>,
    /// Samples whose contribution was NaN/Inf and was dropped.
    pub nonfinite: u64,
    /// Human-readable lines about what the estimator cannot produce.
    pub notes: Vec<String>,
    /// Rays traced.
    pub rays: u64,
}

/// Renders; `progress(k)` is called as passes complete (k = passes done).
pub fn render(scene: &Scene, estimator: &Estimator, settings: &RenderSettings, progress: &(dyn Fn(u32) + Sync)) -> RenderOutput {
    let _ = (scene, estimator, settings, progress);
    todo!("transport")
}
