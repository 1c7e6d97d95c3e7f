//! Path vertices and the density conversions the MIS weights need.
//!
//! A vertex stores what the strategies need: position, both normals, the
//! direction back along its own subpath, the subpath weight `beta`, and
//! its two area densities: `pdf_fwd`, the density with which its own walk
//! produced it, and `pdf_rev`, the density with which the *other* walk
//! would have produced it (known once the vertex after it is sampled; the
//! strategies recompute it for the vertices next to a connection). Both
//! include the Russian-roulette continuation probability P_j of the vertex
//! that sampled it (docs/notation.md#path-densities).

use crate::camera::Camera;
use crate::material::Bsdf;
use crate::math::{max_channel, Frame, Rgb, Vec2, Vec3};
use crate::scene::Scene;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// y_0, a point on the lens.
    Lens,
    /// x_0, a point sampled on emitter `Vertex::light` with p(y) = L(y)/L.
    Light,
    /// A scattering vertex on a surface of material `material`.
    Surface { material: u32 },
}

#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    pub kind: Kind,
    pub p: Vec3,
    /// Geometric normal (the lens: `forward`; an emitter: its normal).
    pub ng: Vec3,
    /// Shading normal.
    pub ns: Vec3,
    /// Unit direction towards the previous vertex of its own subpath.
    pub wo: Vec3,
    /// Surface vertices: the shading frame `Frame::from_normal(ns)` and
    /// `wo` in it, computed once by the walk (every density and
    /// connection at this vertex uses the same numbers); unused
    /// (`Frame::IDENTITY`, zero) for Lens and Light vertices.
    pub frame: Frame,
    pub wo_local: Vec3,
    /// Subpath weight: the product of f·cos/(p·P) up to this vertex, with
    /// the endpoint factor (1/p(y) for x_0; 1 for the eye side, see
    /// `camera`).
    pub beta: Rgb,
    /// The emitter this vertex lies on (a Light vertex's own; a Surface
    /// vertex's if it emits), or `scene::NO_LIGHT`.
    pub light: u32,
    /// The walk scattered here with a delta lobe.
    pub delta: bool,
    /// Discrete probability of that delta lobe (its density stand-in).
    pub delta_prob: f32,
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    /// Surface vertices: the continuation probability P_j for the arrival
    /// direction `wo` (`continuation` of the material at the local `wo`),
    /// computed once by the walk; unused (0) for Lens and Light vertices.
    pub cont: f32,
    /// S_{k−1} of this vertex v_k, the ratio sum of the recursive
    /// balance/power weights (`recursive`: Georgiev's dVC): Σ_{c=0}^{k−2}
    /// valid_c Π_{l=c}^{k−2} (pdf_rev/pdf_fwd of v_l)^β over its own subpath; 0
    /// for k < 2 and when the estimator has no recursive form.
    pub ratio_sum: f64,
    /// Surface coordinates (u, v) of a Surface vertex, for textured
    /// materials (`Scene::bsdf`); zero elsewhere.
    pub uv: Vec2,
}

/// The lecture's continuation probability P_j = min(1, max_c albedo_c(wo)).
#[inline]
pub fn continuation(bsdf: &dyn Bsdf, wo_local: Vec3) -> f32 {
    continuation_of(bsdf.albedo(wo_local))
}

/// P_j from the directional albedo.
#[inline]
fn continuation_of(albedo: Rgb) -> f32 {
    max_channel(albedo).clamp(0.0, 1.0)
}

/// |cos| at a vertex for area conversions: geometric normal (`forward`
/// for the lens).
#[inline]
pub fn cos_at(v_ng: Vec3, w: Vec3) -> f32 {
    v_ng.dot(w).abs()
}

/// Area density with which vertex `v`, reached by a walk arriving along
/// `arrival` (unit, pointing away from `v` towards where that walk came
/// from), samples the point `target` (normal `target_ng`): the solid-angle
/// density of the direction times P_j (Surface vertices) times
/// |cos θ_target| / d². For a Light vertex the emission density, for the
/// Lens the (whole-image) camera direction density; `arrival` is then unused.
pub fn pdf_area(scene: &Scene, v: &Vertex, arrival: Vec3, target: Vec3, target_ng: Vec3) -> f64 {
    pdf_area_with(
        scene,
        v,
        || (v.frame, v.frame.to_local(arrival)),
        None,
        target,
        target_ng,
    )
}

/// [`pdf_area`] for the walk's own arrival direction `v.wo`, with the
/// continuation probability P_j taken from `v.cont` (the same number the
/// walk computed from the same inputs, so the result is bit-identical).
#[inline]
pub fn pdf_area_own(scene: &Scene, v: &Vertex, target: Vec3, target_ng: Vec3) -> f64 {
    pdf_area_with(
        scene,
        v,
        || (v.frame, v.wo_local),
        Some(v.cont),
        target,
        target_ng,
    )
}

/// [`pdf_area`] with the arrival direction already in `v`'s shading frame
/// (`arrival_local` = `v.frame.to_local(arrival)`; bit-identical).
#[inline]
pub fn pdf_area_local(
    scene: &Scene,
    v: &Vertex,
    arrival_local: Vec3,
    target: Vec3,
    target_ng: Vec3,
) -> f64 {
    pdf_area_with(
        scene,
        v,
        || (v.frame, arrival_local),
        None,
        target,
        target_ng,
    )
}

#[inline(always)]
fn pdf_area_with(
    scene: &Scene,
    v: &Vertex,
    local: impl FnOnce() -> (Frame, Vec3),
    cont: Option<f32>,
    target: Vec3,
    target_ng: Vec3,
) -> f64 {
    let d = target - v.p;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return 0.0;
    }
    let w = d / d2.sqrt();
    let pdf_dir = match v.kind {
        Kind::Lens => lens_pdf_dir(&scene.camera, v.ng, w),
        Kind::Light => scene.lights.pdf_direction(v.light, v.ng, w) as f64,
        Kind::Surface { material } => {
            let bsdf = &*scene.bsdf(material, v.uv);
            let (frame, a) = local();
            let (pd, p_cont) = match (v.delta, cont) {
                (true, c) => (v.delta_prob, c.unwrap_or_else(|| continuation(bsdf, a))),
                (false, Some(c)) => (bsdf.pdf(a, frame.to_local(w)), c),
                // the density and P_j of one arrival direction in one call
                (false, None) => {
                    let (pd, albedo) = bsdf.pdf_albedo(a, frame.to_local(w));
                    (pd, continuation_of(albedo))
                }
            };
            pd as f64 * p_cont as f64
        }
    };
    area_density(pdf_dir, target_ng, w, d2)
}

/// The last step of [`pdf_area`]: a direction density `pdf_dir` (P_j
/// included) towards a target at squared distance `d2` along unit `w`
/// with normal `target_ng`, as an area density pdf_dir·|cos θ_target|/d².
/// A connection that already has its end's density uses it directly
/// (the same operations, so the same bits as `pdf_area`).
#[inline(always)]
pub fn area_density(pdf_dir: f64, target_ng: Vec3, w: Vec3, d2: f32) -> f64 {
    pdf_dir * cos_at(target_ng, w) as f64 / d2 as f64
}

fn lens_pdf_dir(camera: &Camera, forward: Vec3, w: Vec3) -> f64 {
    let c = forward.dot(w);
    if c <= 0.0 {
        0.0
    } else {
        camera.pdf_direction(c) as f64
    }
}
