//! Bounding volume hierarchy over the scene's shapes, built with a binned
//! surface-area heuristic; closest-hit and any-hit (shadow) queries.
//!
//! Build: top-down, 16 centroid bins on each of the three axes, SAH cost
//! `C_T + Σ_side A(side)/A(node)·N(side)` (intersection cost 1, traversal
//! cost [`COST_TRAVERSAL`]) against the leaf cost `N`; leaves hold at most
//! [`MAX_LEAF`] primitives. Below depth [`MEDIAN_DEPTH`] splits fall back
//! to the object median, so the depth (and the traversal stack) stays
//! bounded. Nodes are flattened in depth-first order (left child follows
//! its parent); primitives are copied into leaf order (triangle vertices,
//! or sphere centre and radius) beside an index array into `shapes`.
//!
//! Traversal: slab tests on SIMD lanes (`Vec3A`) with a precomputed
//! reciprocal direction (zero components replaced by ±`f32::MAX`, so no
//! `0·∞` NaN arises), the far
//! end of every slab interval widened by `1 + 2γ₃` (pbrt's conservative
//! bound) so that flat boxes (axis-aligned triangles) are never missed.
//! Both children of an interior node are tested; the nearer is visited
//! first, the farther is pushed with its entry distance and skipped on pop
//! when a closer hit has been found. Any-hit queries return at the first
//! primitive hit.

use super::shape::{intersect_sphere, intersect_triangle, TriRay};
use super::{Aabb, Hit, Ray, Shape};
use crate::math::Vec3;
use glam::Vec3A;

/// Number of centroid bins per axis.
pub const BINS: usize = 16;
/// Largest leaf.
pub const MAX_LEAF: usize = 4;
/// Traversal cost relative to one primitive test.
pub const COST_TRAVERSAL: f32 = 0.5;
/// Depth from which nodes are split at the object median.
pub const MEDIAN_DEPTH: usize = 48;
/// Traversal stack size: `MEDIAN_DEPTH + 32` levels suffice below 2³² prims.
const STACK: usize = 96;
/// Stack size for trees shallower than it (most scenes): a smaller array to
/// initialize per ray.
const STACK_SMALL: usize = 32;
/// Flag in `prim_ids` marking a sphere.
const SPHERE_BIT: u32 = 1 << 31;
/// `1 + 2γ₃` with `γₙ = nε/(1 − nε)`, `ε = 2⁻²⁴`.
const SLAB_WIDEN: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A flattened node: bounds `lo`, `hi` (SIMD lanes x, y, z); interior
/// (`count == 0`): `offset` = right child, the left child is the next
/// node; leaf: primitives `offset .. offset + count`.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3A,
    hi: Vec3A,
    offset: u32,
    count: u32,
}

/// A primitive in leaf order: triangle vertices, or a sphere as
/// `[centre, (radius, 0, 0), 0]`.
#[derive(Clone, Copy, Debug)]
struct Packed {
    v: [Vec3; 3],
}

pub struct Bvh {
    nodes: Vec<Node>,
    prims: Vec<Packed>,
    /// Index into `shapes` of each packed primitive, `SPHERE_BIT` for spheres.
    prim_ids: Vec<u32>,
    /// Deepest leaf (root = 0).
    depth: usize,
}

struct BuildPrim {
    bounds: Aabb,
    centroid: Vec3,
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: u32,
}

/// Node of the builder: chosen split (axis, bin) or a leaf.
enum Split {
    Leaf,
    Bin { axis: usize, bin: usize },
    Median { axis: usize },
}

impl Bvh {
    pub fn build(shapes: &[Shape]) -> Bvh {
        assert!(
            shapes.len() < SPHERE_BIT as usize,
            "too many primitives for the BVH"
        );
        let info: Vec<BuildPrim> = shapes
            .iter()
            .map(|s| {
                let bounds = s.bounds();
                BuildPrim {
                    bounds,
                    centroid: bounds.centroid(),
                }
            })
            .collect();
        let mut refs: Vec<u32> = (0..shapes.len() as u32).collect();
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * shapes.len()),
            prims: Vec::with_capacity(shapes.len()),
            prim_ids: Vec::with_capacity(shapes.len()),
            depth: 0,
        };
        if !shapes.is_empty() {
            bvh.build_node(&info, &mut refs, 0, 0);
        }
        for &r in &refs {
            match &shapes[r as usize] {
                Shape::Triangle { p, .. } => {
                    bvh.prims.push(Packed { v: *p });
                    bvh.prim_ids.push(r);
                }
                Shape::Sphere { center, radius } => {
                    bvh.prims.push(Packed {
                        v: [*center, Vec3::new(*radius, 0.0, 0.0), Vec3::ZERO],
                    });
                    bvh.prim_ids.push(r | SPHERE_BIT);
                }
            }
        }
        bvh
    }

    /// Number of nodes (0 for an empty scene).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Depth of the deepest leaf (the root has depth 0).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Builds the subtree over `refs` (prims `first ..` in leaf order) and
    /// returns its node index.
    fn build_node(
        &mut self,
        info: &[BuildPrim],
        refs: &mut [u32],
        first: usize,
        depth: usize,
    ) -> u32 {
        let index = self.nodes.len();
        let mut bounds = Aabb::EMPTY;
        let mut cbounds = Aabb::EMPTY;
        for &r in refs.iter() {
            bounds = bounds.union(&info[r as usize].bounds);
            cbounds = cbounds.grow(info[r as usize].centroid);
        }
        self.nodes.push(Node {
            lo: bounds.min.into(),
            hi: bounds.max.into(),
            offset: first as u32,
            count: refs.len() as u32,
        });
        self.depth = self.depth.max(depth);

        let mid = match choose_split(info, refs, &bounds, &cbounds, depth) {
            Split::Leaf => return index as u32,
            Split::Bin { axis, bin } => {
                let (lo, ext) = (cbounds.min[axis], cbounds.max[axis] - cbounds.min[axis]);
                partition(refs, |r| {
                    bin_of(info[r as usize].centroid[axis], lo, ext) <= bin
                })
            }
            Split::Median { axis } => {
                let m = refs.len() / 2;
                refs.select_nth_unstable_by(m, |&x, &y| {
                    let (cx, cy) = (
                        info[x as usize].centroid[axis],
                        info[y as usize].centroid[axis],
                    );
                    cx.total_cmp(&cy)
                });
                m
            }
        };
        let (left, right) = refs.split_at_mut(mid);
        self.build_node(info, left, first, depth + 1);
        let r = self.build_node(info, right, first + mid, depth + 1);
        self.nodes[index].offset = r;
        self.nodes[index].count = 0;
        index as u32
    }

    /// Closest hit with `t ∈ (0, ray.t_max)`, `prim` = index into `shapes`.
    #[inline]
    pub fn intersect(&self, shapes: &[Shape], ray: &Ray) -> Option<Hit> {
        debug_assert_eq!(
            shapes.len(),
            self.prims.len(),
            "BVH built over other shapes"
        );
        if self.depth < STACK_SMALL {
            self.traverse::<false, STACK_SMALL>(ray)
        } else {
            self.traverse::<false, STACK>(ray)
        }
    }

    /// Any hit with `t ∈ (0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        debug_assert_eq!(
            shapes.len(),
            self.prims.len(),
            "BVH built over other shapes"
        );
        if self.depth < STACK_SMALL {
            self.traverse::<true, STACK_SMALL>(ray).is_some()
        } else {
            self.traverse::<true, STACK>(ray).is_some()
        }
    }

    /// The traversal loop; `ANY` returns at the first hit found. `N` > the
    /// tree depth bounds the stack (at most one entry per level is pushed).
    #[inline(always)]
    fn traverse<const ANY: bool, const N: usize>(&self, ray: &Ray) -> Option<Hit> {
        if self.nodes.is_empty() || !(ray.t_max > 0.0) {
            return None;
        }
        // A zero or non-finite direction or origin cannot hit anything
        // (exactly when `TriRay::new` fails); the triangle constants are
        // built at the first triangle reached (shadow rays often reach none).
        let d = ray.dir;
        if !d.is_finite() || !ray.origin.is_finite() || d.abs().max_element() == 0.0 {
            return None;
        }
        let mut tri: Option<TriRay> = None;
        let q = SlabRay::new(ray);
        let mut t_best = ray.t_max;
        let mut best: Option<(usize, f32, f32)> = None;

        let nodes = &self.nodes[..];
        if q.enter(&nodes[0], t_best) == f32::INFINITY {
            return None;
        }
        let mut stack = [(0u32, 0.0f32); N];
        let mut sp = 0usize;
        let mut cur = 0usize;
        loop {
            let node = &nodes[cur];
            if node.count == 0 {
                let (l, r) = (cur + 1, node.offset as usize);
                let tl = q.enter(&nodes[l], t_best);
                let tr = q.enter(&nodes[r], t_best);
                let (near, t_near, far, t_far) = if tl <= tr {
                    (l, tl, r, tr)
                } else {
                    (r, tr, l, tl)
                };
                if t_near != f32::INFINITY {
                    if t_far != f32::INFINITY {
                        stack[sp] = (far as u32, t_far);
                        sp += 1;
                    }
                    cur = near;
                    continue;
                }
            } else {
                let start = node.offset as usize;
                let end = start + node.count as usize;
                for i in start..end {
                    let id = self.prim_ids[i];
                    let v = &self.prims[i].v;
                    if id & SPHERE_BIT == 0 {
                        if tri.is_none() {
                            tri = TriRay::new(ray);
                        }
                        let hit = tri.as_ref().and_then(|r| intersect_triangle(r, v, t_best));
                        if let Some((t, b1, b2)) = hit {
                            t_best = t;
                            best = Some((i, b1, b2));
                            if ANY {
                                break;
                            }
                        }
                    } else if let Some(t) = intersect_sphere(v[0], v[1].x, ray, t_best) {
                        t_best = t;
                        best = Some((i, 0.0, 0.0));
                        if ANY {
                            break;
                        }
                    }
                }
                if ANY && best.is_some() {
                    break;
                }
            }
            // Pop the next node still nearer than the best hit.
            loop {
                if sp == 0 {
                    return best.map(|(i, b1, b2)| Hit {
                        t: t_best,
                        prim: self.prim_ids[i] & !SPHERE_BIT,
                        b1,
                        b2,
                    });
                }
                sp -= 1;
                let (n, t) = stack[sp];
                if t < t_best {
                    cur = n as usize;
                    break;
                }
            }
        }
        best.map(|(i, b1, b2)| Hit {
            t: t_best,
            prim: self.prim_ids[i] & !SPHERE_BIT,
            b1,
            b2,
        })
    }
}

/// Per-ray slab-test constants: origin and reciprocal direction (SIMD).
struct SlabRay {
    o: Vec3A,
    inv: Vec3A,
}

impl SlabRay {
    #[inline(always)]
    fn new(ray: &Ray) -> SlabRay {
        let rcp = |d: f32| {
            let r = 1.0 / d;
            if r.is_finite() {
                r
            } else {
                f32::MAX.copysign(d)
            }
        };
        SlabRay {
            o: ray.origin.into(),
            inv: Vec3A::new(rcp(ray.dir.x), rcp(ray.dir.y), rcp(ray.dir.z)),
        }
    }

    /// Entry distance into the node's box if the ray meets it within
    /// `[0, t_max]`, else `+∞`. Per axis the slab distances of both bounds
    /// are computed at once; the nearer is the entry, the farther (times
    /// `1 + 2γ₃`) the exit. No NaN can arise: `inv` is finite.
    #[inline(always)]
    fn enter(&self, node: &Node, t_max: f32) -> f32 {
        let a = (node.lo - self.o) * self.inv;
        let b = (node.hi - self.o) * self.inv;
        let t0 = a.min(b).max_element().max(0.0);
        let t1 = (a.max(b) * SLAB_WIDEN).min_element().min(t_max);
        if t0 <= t1 {
            t0
        } else {
            f32::INFINITY
        }
    }
}

/// Bin of a centroid coordinate `c` in `[lo, lo + ext]`.
#[inline]
fn bin_of(c: f32, lo: f32, ext: f32) -> usize {
    let x = (c - lo) / ext * BINS as f32;
    (x as usize).min(BINS - 1)
}

/// Stable-enough in-place partition; returns the number of `pred` items.
fn partition(refs: &mut [u32], pred: impl Fn(u32) -> bool) -> usize {
    let mut i = 0;
    for j in 0..refs.len() {
        if pred(refs[j]) {
            refs.swap(i, j);
            i += 1;
        }
    }
    i
}

/// SAH split choice over `BINS` centroid bins on all three axes.
fn choose_split(info: &[BuildPrim], refs: &[u32], bounds: &Aabb, cb: &Aabb, depth: usize) -> Split {
    let n = refs.len();
    if n == 1 {
        return Split::Leaf;
    }
    let ext = cb.max - cb.min;
    let widest = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    if !(ext[widest] > 0.0) {
        // All centroids coincide: no spatial split exists.
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median { axis: widest }
        };
    }
    if depth >= MEDIAN_DEPTH && n > MAX_LEAF {
        return Split::Median { axis: widest };
    }

    let empty = Bin {
        bounds: Aabb::EMPTY,
        count: 0,
    };
    let mut bins = [[empty; BINS]; 3];
    for &r in refs {
        let p = &info[r as usize];
        for (axis, bins) in bins.iter_mut().enumerate() {
            if ext[axis] > 0.0 {
                let k = bin_of(p.centroid[axis], cb.min[axis], ext[axis]);
                bins[k].bounds = bins[k].bounds.union(&p.bounds);
                bins[k].count += 1;
            }
        }
    }
    let mut best_cost = f32::INFINITY;
    let mut best = None;
    for (axis, bins) in bins.iter().enumerate() {
        if !(ext[axis] > 0.0) {
            continue;
        }
        // right[i]: cost share of bins i+1.. (split after bin i).
        let mut right_cost = [0.0f32; BINS];
        let (mut rb, mut rc) = (Aabb::EMPTY, 0u32);
        for i in (1..BINS).rev() {
            rb = rb.union(&bins[i].bounds);
            rc += bins[i].count;
            right_cost[i - 1] = if rc > 0 {
                rb.surface_area() * rc as f32
            } else {
                f32::NAN
            };
        }
        let (mut lb, mut lc) = (Aabb::EMPTY, 0u32);
        for i in 0..BINS - 1 {
            lb = lb.union(&bins[i].bounds);
            lc += bins[i].count;
            if lc == 0 || lc as usize == n {
                continue;
            }
            let cost = lb.surface_area() * lc as f32 + right_cost[i];
            if cost < best_cost {
                best_cost = cost;
                best = Some((axis, i));
            }
        }
    }
    let Some((axis, bin)) = best else {
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median { axis: widest }
        };
    };
    if n <= MAX_LEAF {
        let area = bounds.surface_area();
        let split_cost = if area > 0.0 {
            COST_TRAVERSAL + best_cost / area
        } else {
            f32::INFINITY
        };
        if !(split_cost < n as f32) {
            return Split::Leaf;
        }
    }
    Split::Bin { axis, bin }
}
