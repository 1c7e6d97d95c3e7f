//! The random walk of either subpath (src/transport/bdpt.rs, module doc):
//! vertices with their densities p→, p← and, for the recursive weights,
//! the subpath's ratio sum (`recursive`).

use crate::geometry::{offset_ray_origin, Ray};
use crate::material::Mode;
use crate::math::{Frame, Rgb, Vec3};
use crate::rng::Sampler;
use crate::scene::Scene;

use super::recursive::{step, Heuristic};
use super::tape::HitTape;
use super::vertex::{
    at_infinity, continuation, forward_edge, pdf_area_back, pdf_dir_own, BackEdge, Kind, Vertex,
};

/// A light-walk ray that crossed the lens: C_{i,−1} with x_i = `p`.
#[derive(Clone, Copy, Debug)]
pub(super) struct LensHit {
    pub(super) i: usize,
    pub(super) p: Vec3,
    pub(super) beta: Rgb,
}

/// How a walk samples: the transport mode, the most vertices of the
/// subpath, whether it divides by P_j (false only for a negative control)
/// and, for the recursive weights, the heuristic and valid_0 of its side
/// (`recursive`: true for the light side, a hittable lens for the eye side).
pub(super) struct WalkSpec {
    pub(super) mode: Mode,
    pub(super) max_len: usize,
    pub(super) divide_by_rr: bool,
    pub(super) ratio_sums: Option<(Heuristic, bool)>,
    /// An eye walk in a scene with an environment light: its index. A ray
    /// that escapes then ends the walk on the vertex at infinity.
    pub(super) escape: Option<u32>,
}

/// The random walk of either subpath, from its last vertex in direction
/// `dir` (already sampled there) with subpath weight `beta`.
///
/// All MIS densities are computed from vertex positions (`pdf_area`), never
/// from the sampled direction: the offset ray origins make the two differ
/// slightly, and only a density that is a function of the path alone is
/// the same whichever strategy produced the path (tests/it/mis_weights/).
/// `tape`: records or replays the closest hits (`tape`; the light walk of
/// the tile-major pyramid). Returns the number of rays traced.
#[allow(clippy::too_many_arguments)]
pub(super) fn walk(
    scene: &Scene,
    sampler: &mut Sampler,
    path: &mut Vec<Vertex>,
    mut lens_hits: Option<&mut Vec<LensHit>>,
    mut tape: Option<&mut HitTape>,
    mut dir: Vec3,
    mut beta: Rgb,
    spec: &WalkSpec,
) -> u64 {
    let (mode, max_len) = (spec.mode, spec.max_len);
    let mut rays = 0;
    while path.len() < max_len {
        let prev = path.last().expect("walk starts from an endpoint");
        // The lens is no surface: an offset there would move the eye
        // (7.8e-4 forward in the Cornell box, enough to shift the light's
        // edge by 0.006 px against the connections to y_0). Surfaces
        // leave along their normal.
        // The environment's x_0 holds the ray's origin on its disc.
        let origin = if prev.kind == Kind::Lens || at_infinity(scene, prev) {
            prev.p
        } else {
            offset_ray_origin(prev.p, prev.ng, dir)
        };
        let ray = Ray::new(origin, dir);
        rays += 1;
        let hit = match tape.as_deref_mut() {
            Some(tape) => tape.intersect(scene, &ray),
            None => scene.intersect(&ray),
        };
        if let Some(hits) = lens_hits.as_deref_mut() {
            let t_max = hit.map_or(f32::INFINITY, |(h, _)| h.t);
            if let Some((_, q)) = scene.camera.intersect_lens(&Ray { t_max, ..ray }) {
                hits.push(LensHit {
                    i: path.len(),
                    p: q,
                    beta,
                });
            }
        }
        let Some((h, sp)) = hit else {
            if let Some(light) = spec.escape {
                escape(scene, path, light, dir, beta, spec);
            }
            break;
        };
        let prim = scene.prims[h.prim as usize];
        let uv = scene.uv_at(&h);
        let bsdf_at = scene.bsdf(prim.material, uv);
        let bsdf = &*bsdf_at;
        // from the environment's x_0 at infinity: exactly d
        let wo = if at_infinity(scene, prev) {
            -dir
        } else {
            (prev.p - sp.p).try_normalize().unwrap_or(-dir)
        };
        let frame = Frame::from_normal(sp.ns);
        let wo_local = frame.to_local(wo);
        let p_cont = continuation(bsdf, wo_local);
        let (pdf_fwd, back) = forward_edge(scene, prev, sp.p, sp.ng, &frame);
        path.push(Vertex {
            kind: Kind::Surface {
                material: prim.material,
            },
            p: sp.p,
            ng: sp.ng,
            ns: sp.ns,
            wo,
            frame,
            wo_local,
            back,
            beta,
            light: prim.light,
            delta: bsdf.is_delta(),
            delta_prob: 0.0,
            pdf_fwd: pdf_fwd as f32,
            pdf_rev: 0.0,
            cont: p_cont,
            ratio_sum: 0.0,
            uv,
        });
        let k = path.len() - 1;
        close_reverse(scene, path, wo, spec);
        if path.len() >= max_len {
            break;
        }
        // Russian roulette with P_j, then the material's direction.
        if p_cont <= 0.0 || sampler.next_f32() >= p_cont {
            break;
        }
        let uc = sampler.next_f32();
        let Some(bs) = bsdf.sample(wo_local, uc, sampler.next_2d(), mode) else {
            break;
        };
        if !(bs.pdf > 0.0) {
            break;
        }
        let wi = frame.to_world(bs.wi);
        let rr = if spec.divide_by_rr { p_cont } else { 1.0 };
        let mut factor = bs.f * (bs.wi.z.abs() / (bs.pdf * rr));
        if mode == Mode::Importance {
            factor *= shading_correction(sp.ng, sp.ns, wo, wi);
        }
        beta *= factor;
        if bs.delta {
            path[k].delta_prob = bs.pdf;
        }
        dir = wi;
        if !(beta.max_element() > 0.0) || !beta.is_finite() {
            break;
        }
    }
    rays
}

/// With vertex v_k just pushed (arriving along `wo`, unit, from v_k
/// towards v_{k−1}), k ≥ 2: the density p←(v_{k−2}) with which a walk
/// coming the other way (from v_k, through v_{k−1}) samples v_{k−2}, and
/// S_{k−1} = q(v_{k−2})·(valid_{k−2} + S_{k−2}) of v_k (`recursive`).
/// The edge v_{k−1} → v_{k−2} is v_{k−1}'s [`BackEdge`] (a light walk's
/// x_0 at infinity, the environment, is sampled in solid angle there).
#[inline(always)]
fn close_reverse(scene: &Scene, path: &mut [Vertex], wo: Vec3, spec: &WalkSpec) {
    let k = path.len() - 1;
    if k < 2 {
        return;
    }
    let b = &path[k - 1];
    let rev = pdf_area_back(scene, b, b.frame.to_local(-wo)) as f32;
    path[k - 2].pdf_rev = rev;
    // With p←(v_{k−2}) final: S_{k−1} = q(v_{k−2})·(valid_{k−2} + S_{k−2}).
    if let Some((h, valid_0)) = spec.ratio_sums {
        let c = k - 2;
        let valid = if c == 0 {
            valid_0
        } else {
            !(path[c - 1].delta | path[c].delta)
        };
        let q = h.ratio(path[c].pdf_rev as f64, path[c].pdf_fwd as f64);
        path[k].ratio_sum = step(path[k - 1].ratio_sum, q, valid);
    }
}

/// An eye walk's ray in direction `dir` escaped: it reaches the
/// environment light `light` at infinity. Pushes that vertex (kind Light,
/// `ng` = `ns` = `dir`, `p` out along `dir` beyond the bounding sphere)
/// with p→ the solid-angle density of `dir` at the previous vertex
/// (times its P_j), for C_{−1,j}.
fn escape(
    scene: &Scene,
    path: &mut Vec<Vertex>,
    light: u32,
    dir: Vec3,
    beta: Rgb,
    spec: &WalkSpec,
) {
    let prev = path.last().expect("walk starts from an endpoint");
    let far = scene
        .lights
        .env
        .as_ref()
        .map_or(1.0, |e| 2.0 * e.radius + (prev.p - e.center).length());
    // (a surface prev: its frame and local wo; the lens: no arrival)
    let pdf_fwd = pdf_dir_own(scene, prev, dir) as f32;
    let p = prev.p + dir * far;
    path.push(Vertex {
        kind: Kind::Light,
        p,
        ng: dir,
        ns: dir,
        wo: -dir,
        frame: Frame::IDENTITY,
        wo_local: Vec3::ZERO,
        back: BackEdge::default(),
        beta,
        light,
        delta: false,
        delta_prob: 0.0,
        pdf_fwd,
        pdf_rev: 0.0,
        cont: 0.0,
        ratio_sum: 0.0,
        uv: crate::math::Vec2::ZERO,
    });
    close_reverse(scene, path, -dir, spec);
}

/// The adjoint correction for shading normals on the light side
/// (Veach 1996): |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|).
#[inline]
pub(super) fn shading_correction(ng: Vec3, ns: Vec3, wo: Vec3, wi: Vec3) -> f32 {
    let den = wo.dot(ng).abs() * wi.dot(ns).abs();
    if den <= 0.0 {
        0.0
    } else {
        wo.dot(ns).abs() * wi.dot(ng).abs() / den
    }
}
