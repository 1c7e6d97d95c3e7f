//! Bounding volume hierarchy over the scene's shapes: a binary SAH build
//! (`build`) collapsed into a 4-wide tree with leaf blocks of four
//! primitives (`wide`); closest-hit and any-hit (shadow) queries with
//! SIMD box and triangle tests.
//!
//! Results: the closest hit with `t ∈ (0, t_max)`, and among hits at
//! exactly the same distance the one of lowest shape index, which makes
//! the answer a function of the shapes and the ray alone (independent of
//! the tree and the traversal order): bit for bit that of testing every
//! shape in order, keeping only strictly nearer hits.
//!
//! Box test, four children at once: slab distances of both bounds per
//! axis with a precomputed reciprocal direction (zero components
//! replaced by ±`f32::MAX`, so no `0·∞` NaN arises), the far end of every
//! slab interval widened by `1 + 2γ₃` (pbrt's conservative bound) so that
//! flat boxes (axis-aligned triangles) are never missed. The children hit
//! are visited nearest first; the others are pushed with their entry
//! distance and skipped on pop when a strictly closer hit has been found.
//!
//! Triangle test, four triangles at once: the watertight test of
//! `shape::intersect_triangle` in SIMD lanes with the same operations in
//! the same order (so the same bits); a lane whose edge function is
//! exactly zero falls back to the scalar test, whose f64 recomputation
//! decides it. Spheres are tested one lane at a time.

mod build;
mod wide;

use glam::{BVec4A, Vec4};

use super::shape::{intersect_sphere, intersect_triangle, TriRay};
use super::{Hit, Ray, Shape};
pub use build::{BINS, COST_TRAVERSAL, MAX_LEAF, MEDIAN_DEPTH};
use wide::{leaf_blocks, Block, ChildRef, Node4, WideTree, EMPTY, LEAF_BIT, SPHERE_BIT};

/// Traversal stack for trees of at most `STACK_SMALL / 3` 4-wide levels
/// (at most three children are pushed per level); deeper trees use `STACK`.
const STACK_SMALL: usize = 64;
const STACK: usize = 3 * 100;
/// `1 + 2γ₃` with `γₙ = nε/(1 − nε)`, `ε = 2⁻²⁴`.
const SLAB_WIDEN: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

pub struct Bvh {
    nodes: Vec<Node4>,
    blocks: Vec<Block>,
    root: ChildRef,
    /// Shapes the tree was built over (0: empty, nothing to traverse).
    prims: usize,
    /// Deepest leaf of the binary SAH tree (root = 0).
    depth: usize,
    /// 4-wide levels of interior nodes.
    levels: usize,
    /// Nodes of the binary SAH tree.
    binary_nodes: usize,
}

impl Bvh {
    pub fn build(shapes: &[Shape]) -> Bvh {
        assert!(
            shapes.len() < (SPHERE_BIT - 1) as usize,
            "too many primitives for the BVH"
        );
        let tree = build::BinaryTree::build(shapes);
        let wide = WideTree::collapse(&tree, shapes);
        Bvh {
            nodes: wide.nodes,
            blocks: wide.blocks,
            root: wide.root,
            prims: shapes.len(),
            depth: tree.depth,
            levels: wide.levels,
            binary_nodes: tree.nodes.len(),
        }
    }

    /// Number of nodes of the binary SAH tree the 4-wide tree was
    /// collapsed from (0 for an empty scene, 1 for a single leaf).
    pub fn node_count(&self) -> usize {
        self.binary_nodes
    }

    /// Number of 4-wide interior nodes and of leaf blocks, and the
    /// memory of both in bytes.
    pub fn wide_stats(&self) -> (usize, usize, usize) {
        (
            self.nodes.len(),
            self.blocks.len(),
            self.nodes.len() * std::mem::size_of::<Node4>()
                + self.blocks.len() * std::mem::size_of::<Block>(),
        )
    }

    /// Depth of the deepest leaf of the binary SAH tree (the root has depth 0).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Closest hit with `t ∈ (0, ray.t_max)`, `prim` = index into `shapes`.
    #[inline]
    pub fn intersect(&self, shapes: &[Shape], ray: &Ray) -> Option<Hit> {
        debug_assert_eq!(shapes.len(), self.prims, "BVH built over other shapes");
        if 3 * self.levels < STACK_SMALL {
            self.traverse::<false, STACK_SMALL>(ray)
        } else {
            self.traverse::<false, STACK>(ray)
        }
    }

    /// Any hit with `t ∈ (0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        debug_assert_eq!(shapes.len(), self.prims, "BVH built over other shapes");
        if 3 * self.levels < STACK_SMALL {
            self.traverse::<true, STACK_SMALL>(ray).is_some()
        } else {
            self.traverse::<true, STACK>(ray).is_some()
        }
    }

    /// Asks the cache for the node or first leaf block of `c` (a child
    /// pushed for later: its fetch overlaps the nearer subtree's work).
    #[inline(always)]
    fn prefetch(&self, c: ChildRef) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let p = if c & LEAF_BIT == 0 {
                self.nodes.as_ptr().wrapping_add(c as usize) as *const i8
            } else {
                self.blocks.as_ptr().wrapping_add(leaf_blocks(c).0) as *const i8
            };
            // SAFETY: prefetching has no effect on memory; any address is allowed.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(p);
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(128));
            }
        }
    }

    /// The traversal loop; `ANY` returns at the first hit found. `N` >
    /// three times the number of 4-wide levels bounds the stack.
    #[inline(always)]
    fn traverse<const ANY: bool, const N: usize>(&self, ray: &Ray) -> Option<Hit> {
        if self.prims == 0 || !(ray.t_max > 0.0) {
            return None;
        }
        // A zero or non-finite direction or origin cannot hit anything
        // (exactly when `TriRay::new` fails).
        let d = ray.dir;
        if !d.is_finite() || !ray.origin.is_finite() || d.abs().max_element() == 0.0 {
            return None;
        }
        let tri = TriRay::new(ray)?;
        let q = SlabRay::new(ray);
        let t4 = TriRay4::new(&tri);
        let mut best = Best {
            t: ray.t_max,
            id: EMPTY,
            b1: 0.0,
            b2: 0.0,
        };
        let mut stack = [(0u32, 0.0f32); N];
        let mut sp = 0usize;
        let mut cur = self.root;
        loop {
            if cur & LEAF_BIT == 0 {
                let node = &self.nodes[cur as usize];
                let (t_enter, mask) = q.enter4(node, best.t);
                let mut hits = mask.bitmask() & node.used;
                if hits != 0 {
                    let te = t_enter.to_array();
                    if hits & (hits - 1) == 0 {
                        cur = node.child[hits.trailing_zeros() as usize];
                        continue;
                    }
                    // Two to four children: sort by entry distance (far
                    // first), push all but the nearest, visit it.
                    let mut order = [(0.0f32, 0u32); 4];
                    let mut n = 0;
                    while hits != 0 {
                        let l = hits.trailing_zeros() as usize;
                        hits &= hits - 1;
                        let e = (te[l], node.child[l]);
                        let mut k = n;
                        while k > 0 && order[k - 1].0 < e.0 {
                            order[k] = order[k - 1];
                            k -= 1;
                        }
                        order[k] = e;
                        n += 1;
                    }
                    for &(t, c) in &order[..n - 1] {
                        self.prefetch(c);
                        stack[sp] = (c, t);
                        sp += 1;
                    }
                    cur = order[n - 1].1;
                    continue;
                }
            } else {
                let (first, count) = leaf_blocks(cur);
                for b in &self.blocks[first..first + count] {
                    let found = if b.ids[0] & SPHERE_BIT == 0 {
                        intersect_block(b, ray, &tri, &t4, &mut best, ANY)
                    } else {
                        sphere_block(b, ray, &mut best, ANY)
                    };
                    if ANY && found {
                        return Some(best.hit());
                    }
                }
            }
            // Pop the next node not farther than the best hit.
            loop {
                if sp == 0 {
                    return (best.id != EMPTY).then(|| best.hit());
                }
                sp -= 1;
                let (n, t) = stack[sp];
                if t <= best.t {
                    cur = n;
                    break;
                }
            }
        }
    }
}

/// The best hit so far: distance, block-lane id (`EMPTY`: none), barycentrics.
struct Best {
    t: f32,
    id: u32,
    b1: f32,
    b2: f32,
}

impl Best {
    /// Takes `(t, id)` if strictly nearer, or as near with a lower shape
    /// index (ids compare without the sphere flag).
    #[inline(always)]
    fn offer(&mut self, t: f32, id: u32, b1: f32, b2: f32) -> bool {
        let better = t < self.t || (t == self.t && (id & !SPHERE_BIT) < (self.id & !SPHERE_BIT));
        if better {
            *self = Best { t, id, b1, b2 };
        }
        better
    }

    fn hit(&self) -> Hit {
        Hit {
            t: self.t,
            prim: self.id & !SPHERE_BIT,
            b1: self.b1,
            b2: self.b2,
        }
    }
}

/// The sheared-ray constants of `TriRay` as SIMD splats: origin per
/// permuted axis `(kx, ky, kz)` and the shear `(sx, sy, sz)`.
struct TriRay4 {
    o: [Vec4; 3],
    s: [Vec4; 3],
}

impl TriRay4 {
    #[inline(always)]
    fn new(r: &TriRay) -> TriRay4 {
        let o = r.org.to_array();
        TriRay4 {
            o: [
                Vec4::splat(o[r.k[0]]),
                Vec4::splat(o[r.k[1]]),
                Vec4::splat(o[r.k[2]]),
            ],
            s: r.s.map(Vec4::splat),
        }
    }
}

/// `shape::intersect_triangle` on the four lanes of a triangle block; the
/// hits are offered to `best`. Returns whether any lane hit (for any-hit
/// queries, where `best` then holds that hit).
#[inline(always)]
fn intersect_block(
    b: &Block,
    ray: &Ray,
    tri: &TriRay,
    q: &TriRay4,
    best: &mut Best,
    any: bool,
) -> bool {
    let [kx, ky, kz] = tri.k;
    let [sx, sy, sz] = q.s;
    // Vertex k relative to the origin, permuted axes.
    let rel = |k: usize| {
        let v = &b.v[k];
        (v[kx] - q.o[0], v[ky] - q.o[1], v[kz] - q.o[2])
    };
    let (a, bb, c) = (rel(0), rel(1), rel(2));
    let (ax, ay) = (a.0 - sx * a.2, a.1 - sy * a.2);
    let (bx, by) = (bb.0 - sx * bb.2, bb.1 - sy * bb.2);
    let (cx, cy) = (c.0 - sx * c.2, c.1 - sy * c.2);
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = Vec4::ZERO;
    let used = used_lanes(b);
    let on_edge = (u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero)) & used;
    let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
    let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
    let det = u + v + w;
    let t_scaled = u * (sz * a.2) + v * (sz * bb.2) + w * (sz * c.2);
    let inv_det = Vec4::ONE / det;
    let t = t_scaled * inv_det;
    let t_max = Vec4::splat(ray.t_max);
    let ok = used
        & !on_edge
        & !(neg & pos)
        & !det.cmpeq(zero)
        & t.cmpgt(zero)
        & t.cmplt(t_max)
        & t.cmple(Vec4::splat(best.t));
    let mut found = false;
    let mut lanes = ok.bitmask();
    if lanes != 0 {
        let (ta, b1, b2) = (
            t.to_array(),
            (v * inv_det).to_array(),
            (w * inv_det).to_array(),
        );
        while lanes != 0 {
            let l = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            found |= best.offer(ta[l], b.ids[l], b1[l], b2[l]);
            if any && found {
                return true;
            }
        }
    }
    let mut edge = on_edge.bitmask();
    while edge != 0 {
        let l = edge.trailing_zeros() as usize;
        edge &= edge - 1;
        let p = b.triangle(l);
        if let Some((t, b1, b2)) = intersect_triangle(tri, &p, ray.t_max) {
            found |= best.offer(t, b.ids[l], b1, b2);
            if any && found {
                return true;
            }
        }
    }
    found
}

/// Lanes of a block that hold a primitive.
#[inline(always)]
fn used_lanes(b: &Block) -> BVec4A {
    BVec4A::new(
        b.ids[0] != EMPTY,
        b.ids[1] != EMPTY,
        b.ids[2] != EMPTY,
        b.ids[3] != EMPTY,
    )
}

/// The spheres of a sphere block, one lane at a time.
#[inline(never)]
fn sphere_block(b: &Block, ray: &Ray, best: &mut Best, any: bool) -> bool {
    let mut found = false;
    for l in 0..4 {
        if b.ids[l] == EMPTY {
            continue;
        }
        let c = crate::math::Vec3::new(b.v[0][0][l], b.v[0][1][l], b.v[0][2][l]);
        if let Some(t) = intersect_sphere(c, b.v[1][0][l], ray, ray.t_max) {
            found |= best.offer(t, b.ids[l], 0.0, 0.0);
            if any && found {
                return true;
            }
        }
    }
    found
}

/// Per-ray slab-test constants as SIMD splats: origin and reciprocal
/// direction per axis.
struct SlabRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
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
        let (o, d) = (ray.origin, ray.dir);
        SlabRay {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [
                Vec4::splat(rcp(d.x)),
                Vec4::splat(rcp(d.y)),
                Vec4::splat(rcp(d.z)),
            ],
        }
    }

    /// Entry distances into the four child boxes and the lanes the ray
    /// meets within `[0, t_max]`. Per axis the slab distances of both
    /// bounds; the nearer is the entry, the farther (times `1 + 2γ₃`)
    /// the exit. No NaN can arise: `inv` is finite.
    #[inline(always)]
    fn enter4(&self, n: &Node4, t_max: f32) -> (Vec4, BVec4A) {
        let mut t0 = Vec4::ZERO;
        let mut t1 = Vec4::splat(t_max);
        for a in 0..3 {
            let lo = (n.lo[a] - self.o[a]) * self.inv[a];
            let hi = (n.hi[a] - self.o[a]) * self.inv[a];
            t0 = t0.max(lo.min(hi));
            t1 = t1.min(lo.max(hi) * Vec4::splat(SLAB_WIDEN));
        }
        (t0, t0.cmple(t1))
    }
}
