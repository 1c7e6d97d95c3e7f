//! Bidirectional path tracing, one pixel sample, top to bottom: the light
//! subpath x_0..x_{k*}, the eye subpath y_0..y_k, then every strategy
//! C_{i,j} the estimator (or the pyramid) needs, each with its unweighted
//! contribution and its weight (docs/notation.md#subpaths-and-strategies,
//! #contributions-of-the-strategies).
//!
//! Both walks use the lecture's subcritical sampling: at a surface vertex
//! the walk continues with probability P_j = min(1, max_c albedo_c(wo))
//! and samples a direction with the material's density p_j; the weight
//! f·|cos|/(p_j·P_j) is carried in `beta` (it is exactly albedo/P_j for a
//! Lambertian). Emission starts with throughput 1/p(y) and a
//! cosine-weighted direction; the eye subpath starts with 1/p(y_0) = A_pe
//! at the lens, so that with pixel importance sampling (see `camera`) its
//! throughput at y_1 is exactly 1. Rays leave the lens from y_0 itself (it
//! is no surface) and surfaces along their offset normal. The lens is a transparent
//! sensor: a light-walk ray that crosses it from the front records
//! C_{i,−1} and goes on, so that eye-side and light-side strategies see
//! the same scene.

use crate::geometry::{offset_ray_origin, Ray};
use crate::material::Mode;
use crate::math::{Frame, Rgb, Vec3};
use crate::rng::Sampler;
use crate::scene::{Scene, NO_LIGHT};

use super::mis::{can_produce, strategy_densities, weight, weight_ratio, Combination};
pub use super::plan::{Defect, Plan, Sink};
use super::vertex::{continuation, cos_at, pdf_area, pdf_area_framed, pdf_area_own, Kind, Vertex};

/// A light-walk ray that crossed the lens: C_{i,−1} with x_i = `p`.
#[derive(Clone, Copy, Debug)]
struct LensHit {
    i: usize,
    p: Vec3,
    beta: Rgb,
}

/// Reusable buffers of one worker.
#[derive(Default)]
pub struct Scratch {
    light: Vec<Vertex>,
    eye: Vec<Vertex>,
    lens_hits: Vec<LensHit>,
    mis: Densities,
}

/// The per-vertex densities of the path of one contribution, z_0..z_{n−1}
/// (`fwd` = p→, `rev` = p←), and buffers for the generic weight rules.
#[derive(Default)]
struct Densities {
    fwd: Vec<f64>,
    rev: Vec<f64>,
    delta: Vec<bool>,
    p: Vec<f64>,
    ok: Vec<bool>,
}

/// One pixel sample: both walks and all needed strategies. Returns the
/// number of rays traced.
pub fn sample_pixel(
    plan: &Plan,
    sampler: &mut Sampler,
    px: u32,
    py: u32,
    sc: &mut Scratch,
    sink: &mut impl Sink,
) -> u64 {
    let scene = plan.scene;
    let camera = &scene.camera;
    let mut rays = 0;
    sc.light.clear();
    sc.eye.clear();
    sc.lens_hits.clear();

    // Light subpath: x_0 with p(y) = L(y)/L, a cosine-weighted direction.
    if plan.light_len > 0 {
        let ls = scene
            .lights
            .sample_point(&scene.shapes, sampler.next_f32(), sampler.next_2d());
        let n = ls.point.ng;
        sc.light.push(Vertex {
            kind: Kind::Light,
            p: ls.point.p,
            ng: n,
            ns: n,
            wo: Vec3::ZERO,
            beta: Rgb::splat(1.0 / ls.pdf_area),
            id: ls.light,
            light: ls.light,
            delta: false,
            delta_prob: 0.0,
            pdf_fwd: ls.pdf_area,
            pdf_rev: 0.0,
            cont: 0.0,
        });
        if plan.light_len > 1 {
            let (dir, pdf_dir) = scene
                .lights
                .sample_direction(ls.light, n, sampler.next_2d());
            if pdf_dir > 0.0 {
                let le = scene.lights.radiance(ls.light, n, dir);
                let beta = sc.light[0].beta * le * (n.dot(dir).abs() / pdf_dir);
                let hits = if plan.lens_hittable {
                    Some(&mut sc.lens_hits)
                } else {
                    None
                };
                rays += walk(
                    scene,
                    sampler,
                    &mut sc.light,
                    hits,
                    dir,
                    beta,
                    Mode::Importance,
                    plan.light_len,
                    plan.defect == Defect::DropRussianRoulette,
                );
            }
        }
    }

    // Eye subpath: y_0 on the lens, a direction through the pixel.
    if plan.eye_len > 0 {
        let y0 = camera.sample_lens(sampler.next_2d());
        let raster = glam::Vec2::new(
            px as f32 + sampler.next_f32(),
            py as f32 + sampler.next_f32(),
        );
        let dir = camera.direction_through(y0, raster);
        sc.eye.push(Vertex {
            kind: Kind::Lens,
            p: y0,
            ng: camera.forward,
            ns: camera.forward,
            wo: Vec3::ZERO,
            // 1/p(y_0) = A_pe: with W_e cos/p_ω = 1/A_pe the eye walk then
            // starts with throughput exactly 1 at y_1.
            beta: Rgb::splat(1.0 / camera.lens_pdf_area()),
            id: 0,
            light: NO_LIGHT,
            delta: false,
            delta_prob: 0.0,
            pdf_fwd: camera.lens_pdf_area(),
            pdf_rev: 0.0,
            cont: 0.0,
        });
        if plan.eye_len > 1 {
            rays += walk(
                scene,
                sampler,
                &mut sc.eye,
                None,
                dir,
                Rgb::ONE,
                Mode::Radiance,
                plan.eye_len,
                plan.defect == Defect::DropRussianRoulette,
            );
        }
    }

    // C_{−1,j}: the eye walk itself reached an emitter at y_j.
    for j in 1..sc.eye.len() {
        if sc.eye[j].light != NO_LIGHT && plan.needs(-1, j as i32) {
            eye_hits_light(plan, sc, j, sink);
        }
    }
    // C_{i,−1}: the light walk crossed the lens.
    for h in 0..sc.lens_hits.len() {
        let hit = sc.lens_hits[h];
        if plan.needs(hit.i as i32, -1) {
            light_hits_lens(plan, sc, hit, sink);
        }
    }
    // C_{i,j}, i, j ≥ 0: one deterministic edge x_i — y_j.
    for i in 0..sc.light.len() {
        for j in 0..sc.eye.len() {
            if plan.needs(i as i32, j as i32) {
                rays += connect(plan, sc, i, j, sink);
            }
        }
    }
    rays
}

/// The random walk of either subpath, from its last vertex in direction
/// `dir` (already sampled there) with subpath weight `beta`.
///
/// All MIS densities are computed from vertex positions (`pdf_area`), never
/// from the sampled direction: the offset ray origins make the two differ
/// slightly, and only a density that is a function of the path alone is
/// the same whichever strategy produced the path (tests/mis_weights.rs).
#[allow(clippy::too_many_arguments)]
fn walk(
    scene: &Scene,
    sampler: &mut Sampler,
    path: &mut Vec<Vertex>,
    mut lens_hits: Option<&mut Vec<LensHit>>,
    mut dir: Vec3,
    mut beta: Rgb,
    mode: Mode,
    max_len: usize,
    drop_rr: bool,
) -> u64 {
    let mut rays = 0;
    // Shading frame and local wo of the previous vertex when it is a
    // surface vertex (to reuse in its densities).
    let mut prev_local: Option<(Frame, Vec3)> = None;
    while path.len() < max_len {
        let prev = path.last().expect("walk starts from an endpoint");
        // The lens is no surface: an offset there would move the eye
        // (7.8e-4 forward in the Cornell box, enough to shift the light's
        // edge by 0.006 px against the connections to y_0). Surfaces
        // leave along their normal.
        let origin = if prev.kind == Kind::Lens {
            prev.p
        } else {
            offset_ray_origin(prev.p, prev.ng, dir)
        };
        let ray = Ray::new(origin, dir);
        rays += 1;
        let hit = scene.intersect(&ray);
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
        let Some((h, sp)) = hit else { break };
        let prim = scene.prims[h.prim as usize];
        let bsdf = scene.materials[prim.material as usize].as_ref();
        let wo = (prev.p - sp.p).try_normalize().unwrap_or(-dir);
        let frame = Frame::from_normal(sp.ns);
        let wo_local = frame.to_local(wo);
        let p_cont = continuation(bsdf, wo_local);
        let pdf_fwd = match &prev_local {
            Some((f, wo)) => pdf_area_framed(scene, prev, f, *wo, Some(prev.cont), sp.p, sp.ng),
            None => pdf_area_own(scene, prev, sp.p, sp.ng),
        } as f32;
        path.push(Vertex {
            kind: Kind::Surface,
            p: sp.p,
            ng: sp.ng,
            ns: sp.ns,
            wo,
            beta,
            id: prim.material,
            light: prim.light,
            delta: bsdf.is_delta(),
            delta_prob: 0.0,
            pdf_fwd,
            pdf_rev: 0.0,
            cont: p_cont,
        });
        let k = path.len() - 1;
        if k >= 2 {
            // The density with which a walk coming the other way (from
            // this vertex, through path[k-1]) samples path[k-2].
            let (a, b) = (&path[k - 2], &path[k - 1]);
            let rev = match &prev_local {
                Some((f, _)) => pdf_area_framed(scene, b, f, f.to_local(-wo), None, a.p, a.ng),
                None => pdf_area(scene, b, -wo, a.p, a.ng),
            } as f32;
            path[k - 2].pdf_rev = rev;
        }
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
        let rr = if drop_rr { 1.0 } else { p_cont };
        let mut factor = bs.f * (bs.wi.z.abs() / (bs.pdf * rr));
        if mode == Mode::Importance {
            factor *= shading_correction(sp.ng, sp.ns, wo, wi);
        }
        beta *= factor;
        if bs.delta {
            path[k].delta_prob = bs.pdf;
        }
        dir = wi;
        prev_local = Some((frame, wo_local));
        if !(beta.max_element() > 0.0) || !beta.is_finite() {
            break;
        }
    }
    rays
}

/// The adjoint correction for shading normals on the light side
/// (Veach 1996): |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|).
#[inline]
fn shading_correction(ng: Vec3, ns: Vec3, wo: Vec3, wi: Vec3) -> f32 {
    let den = wo.dot(ng).abs() * wi.dot(ns).abs();
    if den <= 0.0 {
        0.0
    } else {
        wo.dot(ns).abs() * wi.dot(ng).abs() / den
    }
}

/// Weight of strategy s for the path whose densities are in `d`: the
/// one-pass ratio form (`mis::weight_ratio`) for uniform, balance and
/// power, else the strategy densities p_s and `mis::weight`.
fn weigh(plan: &Plan, d: &mut Densities, s: usize) -> f64 {
    let n = d.fwd.len();
    if plan.rule == Combination::Single {
        return if plan.estimator.chosen(n) == Some(s) {
            1.0
        } else {
            0.0
        };
    }
    if let Some(w) = weight_ratio(plan.rule, s, &d.fwd, &d.rev, &d.delta, plan.lens_hittable) {
        return w;
    }
    all_strategies(plan, d);
    weight(plan.rule, s, &d.p, &d.ok)
}

/// Fills `d.p` with p_s for s = 0..=n and `d.ok` with which strategies
/// can produce the path (`mis::strategy_densities`, `mis::can_produce`).
fn all_strategies(plan: &Plan, d: &mut Densities) {
    let n = d.fwd.len();
    d.p.resize(n + 1, 0.0);
    d.ok.resize(n + 1, false);
    strategy_densities(&d.fwd, &d.rev, &mut d.p);
    can_produce(&d.p, &d.delta, plan.lens_hittable, &mut d.ok);
}

/// Hands one contribution of C_{i,j} (strategy s, densities in `d`, the
/// subpaths in `light` and `eye`) to the sink: weight, injected defects
/// (tests), audit (tests).
#[allow(clippy::too_many_arguments)]
fn emit(
    plan: &Plan,
    d: &mut Densities,
    light: &[Vertex],
    eye: &[Vertex],
    i: i32,
    j: i32,
    splat: Option<u32>,
    mut value: Rgb,
    lens: Option<Vertex>,
    sink: &mut impl Sink,
) {
    let s = (i + 1) as usize;
    let n = d.fwd.len();
    let mut w = weigh(plan, d, s);
    match plan.defect {
        Defect::ScaleStrategy {
            i: di,
            j: dj,
            factor,
        } if (di, dj) == (i, j) => value *= factor,
        Defect::ScaleWeights { n: dn, factor } if dn == n => w *= factor,
        _ => {}
    }
    if plan.audit {
        let mut z: Vec<Vertex> = Vec::with_capacity(n);
        // a lens hit is x_i itself: the light vertices are x_0..x_{i-1}
        let light_count = if lens.is_some() { i } else { i + 1 };
        z.extend_from_slice(&light[..light_count.max(0) as usize]);
        z.extend(lens);
        if j >= 0 {
            z.extend(eye[..=j as usize].iter().rev());
        }
        sink.audit(&z, &d.fwd, &d.rev, &d.delta, s);
    }
    if plan.oracle {
        oracle_terms(plan, d, s, splat, value, sink);
    }
    sink.add(i, j, splat, value, w);
}

/// The variance oracle of `check` (src/check/mod.rs): the sample x_t of
/// strategy t with unweighted contribution F_t = f/p_t gives, for every
/// strategy m able to produce the same path, the term
///   f² / (p_m · Σ_u p_u) = F_t² · (p_t / Σ_u p_u) · (p_t / p_m).
/// Summed over the samples of all strategies (one per strategy per pixel
/// sample, as BDPT draws them) this is the balance heuristic's estimate of
/// ∫ f²/p_m, the second moment of C_m used alone, and it is reliable where
/// C_m itself is not: in the paths that C_m samples rarely and that other
/// strategies sample well. Densities from `strategy_densities` (the
/// pyramid's strategies, Russian roulette included), whatever the
/// estimator's own rule.
fn oracle_terms(
    plan: &Plan,
    d: &mut Densities,
    t: usize,
    splat: Option<u32>,
    value: Rgb,
    sink: &mut impl Sink,
) {
    let n = d.fwd.len();
    all_strategies(plan, d);
    if !d.ok[t] {
        return;
    }
    let f2 = [
        (value.x as f64).powi(2),
        (value.y as f64).powi(2),
        (value.z as f64).powi(2),
    ];
    if f2 == [0.0; 3] {
        return;
    }
    let sum: f64 = (0..=n).filter(|&m| d.ok[m]).map(|m| d.p[m]).sum();
    let share = d.p[t] / sum;
    for m in (0..=n).filter(|&m| d.ok[m]) {
        let k = if plan.defect == Defect::OracleWithoutRatio {
            share
        } else {
            share * (d.p[t] / d.p[m])
        };
        if !k.is_finite() {
            continue;
        }
        let i = m as i32 - 1;
        let j = n as i32 - 2 - i;
        sink.second_moment(i, j, splat, [f2[0] * k, f2[1] * k, f2[2] * k]);
    }
}

/// Sizes the density buffers for a path of n vertices. The entries keep
/// stale values: every caller writes all n of them.
fn reset(d: &mut Densities, n: usize) {
    d.fwd.resize(n, 0.0);
    d.rev.resize(n, 0.0);
    d.delta.resize(n, false);
}

/// Copies the light vertices x_0..x_i to z_0..z_i and the eye vertices
/// y_0..y_j to z_{n−1}..z_{n−1−j}.
fn copy_subpaths(
    d: &mut Densities,
    light: &[Vertex],
    eye: &[Vertex],
    i: Option<usize>,
    j: Option<usize>,
) {
    let n = d.fwd.len();
    if let Some(i) = i {
        for (k, v) in light[..=i].iter().enumerate() {
            (d.fwd[k], d.rev[k], d.delta[k]) = (v.pdf_fwd as f64, v.pdf_rev as f64, v.delta);
        }
    }
    if let Some(j) = j {
        for (m, v) in eye[..=j].iter().enumerate() {
            let z = n - 1 - m;
            (d.fwd[z], d.rev[z], d.delta[z]) = (v.pdf_rev as f64, v.pdf_fwd as f64, v.delta);
        }
    }
}

/// C_{−1,j}: y_j lies on an emitter; the path is z_k = y_{j−k}, n = j + 1.
fn eye_hits_light(plan: &Plan, sc: &mut Scratch, j: usize, sink: &mut impl Sink) {
    let scene = plan.scene;
    let y = &sc.eye[j];
    let value = y.beta * scene.lights.radiance(y.light, y.ng, y.wo);
    if !(value.max_element() > 0.0) {
        return;
    }
    let n = j + 1;
    let d = &mut sc.mis;
    reset(d, n);
    copy_subpaths(d, &sc.light, &sc.eye, None, Some(j));
    // y_j as the light endpoint: p(y) and the emission density towards y_{j−1}.
    let prev = &sc.eye[j - 1];
    d.fwd[0] = scene.lights.pdf_point(y.light) as f64;
    d.delta[0] = false;
    let d2 = (prev.p - y.p).length_squared() as f64;
    d.fwd[1] =
        scene.lights.pdf_direction(y.light, y.ng, y.wo) as f64 * cos_at(prev.ng, y.wo) as f64 / d2;
    emit(
        plan, d, &sc.light, &sc.eye, -1, j as i32, None, value, None, sink,
    );
}

/// C_{i,−1}: the light walk crossed the lens at x_i = `hit.p`, n = i + 1.
fn light_hits_lens(plan: &Plan, sc: &mut Scratch, hit: LensHit, sink: &mut impl Sink) {
    let scene = plan.scene;
    let camera = &scene.camera;
    let i = hit.i;
    let prev = sc.light[i - 1];
    let to_prev = (prev.p - hit.p).normalize();
    let Some(raster) = camera.raster_of(hit.p, to_prev) else {
        return;
    };
    let value = hit.beta * camera.importance(to_prev.dot(camera.forward));
    let n = i + 1;
    let d = &mut sc.mis;
    reset(d, n);
    copy_subpaths(d, &sc.light, &sc.eye, Some(i - 1), None);
    let lens = Vertex {
        kind: Kind::Lens,
        p: hit.p,
        ng: camera.forward,
        ns: camera.forward,
        wo: Vec3::ZERO,
        ..prev
    };
    d.fwd[i] = pdf_area_own(scene, &prev, hit.p, camera.forward);
    d.rev[i] = camera.lens_pdf_area() as f64;
    d.delta[i] = false;
    d.rev[i - 1] = pdf_area(scene, &lens, Vec3::ZERO, prev.p, prev.ng);
    if i >= 2 {
        let pp = &sc.light[i - 2];
        d.rev[i - 2] = pdf_area(scene, &prev, -to_prev, pp.p, pp.ng);
    }
    let px = Some(camera.pixel_index(raster) as u32);
    emit(
        plan,
        d,
        &sc.light,
        &sc.eye,
        i as i32,
        -1,
        px,
        value,
        Some(lens),
        sink,
    );
}

/// C_{i,j}, i, j ≥ 0: connect x_i and y_j with one deterministic edge.
fn connect(plan: &Plan, sc: &mut Scratch, i: usize, j: usize, sink: &mut impl Sink) -> u64 {
    let scene = plan.scene;
    let camera = &scene.camera;
    let (x, y) = (&sc.light[i], &sc.eye[j]);
    if (x.kind == Kind::Surface && x.delta) || (y.kind == Kind::Surface && y.delta) {
        return 0;
    }
    let d = y.p - x.p;
    let d2 = d.length_squared();
    if !(d2 > 1e-12) {
        return 0;
    }
    let w = d / d2.sqrt(); // from x_i towards y_j

    // The eye end: W_e at the lens (j = 0, splatted) or f at y_j. `ly`, `lx`:
    // a surface end's shading frame and local wo, wi (reused below).
    let (fy, cos_y, splat, ly) = if j == 0 {
        let Some(r) = camera.raster_of(y.p, -w) else {
            return 0;
        };
        let c = camera.forward.dot(-w);
        (
            Rgb::splat(camera.importance(c)),
            c,
            Some(camera.pixel_index(r) as u32),
            None,
        )
    } else {
        let frame = Frame::from_normal(y.ns);
        let (wo, wi) = (frame.to_local(y.wo), frame.to_local(-w));
        let f = scene.materials[y.id as usize].eval(wo, wi, Mode::Radiance);
        (f, wi.z.abs(), None, Some((frame, wo, wi)))
    };
    // The light end: L_e at x_0 or f at x_i (with the adjoint correction).
    let (fx, cos_x, lx) = if i == 0 {
        (
            scene.lights.radiance(x.id, x.ng, w),
            x.ng.dot(w).abs(),
            None,
        )
    } else {
        let frame = Frame::from_normal(x.ns);
        let (wo, wi) = (frame.to_local(x.wo), frame.to_local(w));
        let f = scene.materials[x.id as usize].eval(wo, wi, Mode::Importance);
        (
            f * shading_correction(x.ng, x.ns, x.wo, w),
            wi.z.abs(),
            Some((frame, wo, wi)),
        )
    };
    let cos_y = match plan.defect {
        Defect::DropConnectionCosine { i: di, j: dj } if (di, dj) == (i as i32, j as i32) => 1.0,
        _ => cos_y,
    };
    let value = x.beta * fx * fy * y.beta * (cos_x * cos_y / d2);
    if !(value.max_element() > 0.0) {
        return 0;
    }
    if !scene.visible(x.p, x.ng, y.p, y.ng) {
        return 1;
    }
    let n = i + j + 2;
    let d = &mut sc.mis;
    reset(d, n);
    copy_subpaths(d, &sc.light, &sc.eye, Some(i), Some(j));
    // Densities around the new edge (`pdf_area` / `pdf_area_own` with the
    // frames at hand).
    match &ly {
        Some((frame, wo, _)) => {
            d.rev[i] = pdf_area_framed(scene, y, frame, *wo, Some(y.cont), x.p, x.ng)
        }
        None => d.rev[i] = pdf_area_own(scene, y, x.p, x.ng),
    }
    match &lx {
        Some((frame, wo, wi)) => {
            let xp = &sc.light[i - 1];
            d.rev[i - 1] = pdf_area_framed(scene, x, frame, *wi, None, xp.p, xp.ng);
            d.fwd[i + 1] = pdf_area_framed(scene, x, frame, *wo, Some(x.cont), y.p, y.ng);
        }
        None => d.fwd[i + 1] = pdf_area_own(scene, x, y.p, y.ng),
    }
    if let Some((frame, _, wi)) = &ly {
        let yp = &sc.eye[j - 1];
        d.fwd[i + 2] = pdf_area_framed(scene, y, frame, *wi, None, yp.p, yp.ng);
    }
    emit(
        plan, d, &sc.light, &sc.eye, i as i32, j as i32, splat, value, None, sink,
    );
    1
}
