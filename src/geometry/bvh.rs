//! Bounding volume hierarchy over the scene's shapes, built with a binned
//! surface-area heuristic; closest-hit and any-hit (shadow) queries.

use super::{Hit, Ray, Shape};

pub struct Bvh {
    // geometry helper: nodes, primitive order, ...
}

impl Bvh {
    pub fn build(shapes: &[Shape]) -> Bvh {
        let _ = shapes;
        todo!("geometry helper")
    }

    /// Closest hit with `t ∈ (0, ray.t_max)`, `prim` = index into `shapes`.
    pub fn intersect(&self, shapes: &[Shape], ray: &Ray) -> Option<Hit> {
        let _ = (shapes, ray);
        todo!("geometry helper")
    }

    /// Any hit with `t ∈ (0, ray.t_max)`.
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        let _ = (shapes, ray);
        todo!("geometry helper")
    }
}
