//! Bounding volume hierarchy over the scene's shapes: a binary SAH build
//! (`build`) collapsed into an 8-wide tree with leaf blocks of four
//! primitives (`wide`); closest-hit and any-hit (shadow) queries with
//! SIMD box (`slab`) and triangle tests. The traversal is compiled twice:
//! portable (SSE2) and for AVX2 + FMA, chosen at run time
//! ([`Bvh::use_avx2`]); both give the same bits.
//!
//! Results: the closest hit with `t ∈ (0, t_max)`, and among hits at
//! exactly the same distance the one of lowest shape index, which makes
//! the answer a function of the shapes and the ray alone (independent of
//! the tree and the traversal order): bit for bit that of testing every
//! shape in order, keeping only strictly nearer hits.
//!
//! Box test, all eight children at once (`slab`): conservative slab
//! distances, so flat boxes are never missed. The children hit are
//! visited nearest first; the others are pushed with their entry
//! distance (and their node or leaf block prefetched) and skipped on pop
//! when a strictly closer hit has been found.
//!
//! Triangle test, four triangles at once: the watertight test of
//! `shape::intersect_triangle` in SIMD lanes with the same operations in
//! the same order (so the same bits); a lane whose edge function is
//! exactly zero falls back to the scalar test, whose f64 recomputation
//! decides it. Spheres are tested one lane at a time.

mod build;
mod slab;
mod wide;

use glam::Vec4;

use super::shape::{intersect_sphere, intersect_triangle, TriRay};
use super::{Hit, Ray, Shape};
pub use build::{
    BINS, COST_TRAVERSAL, COST_TRAVERSAL_LARGE, LARGE, MAX_LEAF, MAX_LEAF_LARGE, MEDIAN_DEPTH,
};
use slab::SlabRay;
pub use wide::WIDTH;
use wide::{leaf_blocks, Block, ChildRef, Node, WideTree, EMPTY, LEAF_BIT, SPHERE_BIT};

/// Traversal stack for trees of fewer than `STACK_SMALL / (WIDTH − 1)`
/// wide levels (at most `WIDTH − 1` children are pushed per level);
/// deeper trees use `STACK`, trees of one or two levels (a small scene's
/// root and its leaves) `STACK_TINY`, which every query zeroes in four
/// stores instead of sixteen.
const STACK_TINY: usize = 16;
const STACK_SMALL: usize = 64;
const STACK: usize = (WIDTH - 1) * 100;

pub struct Bvh {
    nodes: Vec<Node>,
    blocks: Vec<Block>,
    root: ChildRef,
    /// Shapes the tree was built over (0: empty, nothing to traverse).
    prims: usize,
    /// Deepest leaf of the binary SAH tree (root = 0).
    depth: usize,
    /// Wide levels of interior nodes.
    levels: usize,
    /// Nodes of the binary SAH tree.
    binary_nodes: usize,
    /// Traverse with the AVX2 box test (the CPU has it, see [`Bvh::use_avx2`]).
    avx2: bool,
    /// Prefetch the children pushed for later: only for trees larger
    /// than [`PREFETCH_BYTES`] (a smaller one stays in the first-level
    /// cache, where a prefetch only adds instructions).
    prefetches: bool,
}

/// Nodes and leaf blocks of at most this many bytes are not prefetched
/// (a typical first-level data cache).
const PREFETCH_BYTES: usize = 32 << 10;

impl Bvh {
    pub fn build(shapes: &[Shape]) -> Bvh {
        assert!(
            shapes.len() < (SPHERE_BIT - 1) as usize,
            "too many primitives for the BVH"
        );
        let tree = build::BinaryTree::build(shapes);
        let wide = WideTree::collapse(&tree, shapes);
        let mut bvh = Bvh {
            nodes: wide.nodes,
            blocks: wide.blocks,
            root: wide.root,
            prims: shapes.len(),
            depth: tree.depth,
            levels: wide.levels,
            binary_nodes: tree.nodes.len(),
            avx2: false,
            prefetches: false,
        };
        bvh.prefetches = bvh.wide_stats().2 > PREFETCH_BYTES;
        bvh.use_avx2(std::env::var_os("MISLAB_BVH_PORTABLE").is_none());
        bvh
    }

    /// Chooses the traversal: with `on`, the AVX2 one if this CPU has AVX2
    /// and FMA (detected at run time), else the portable SSE2 one. Both
    /// give the same bits. Returns whether AVX2 is now used. `Bvh::build`
    /// turns it on unless the environment variable `MISLAB_BVH_PORTABLE`
    /// is set.
    pub fn use_avx2(&mut self, on: bool) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            self.avx2 = on
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma");
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = on;
        self.avx2
    }

    /// The traversal in use: `"avx2"` or `"sse2"` (portable; on other
    /// architectures glam's own SIMD or scalar code).
    pub fn simd(&self) -> &'static str {
        if self.avx2 {
            "avx2"
        } else {
            "sse2"
        }
    }

    /// Number of nodes of the binary SAH tree the wide tree was
    /// collapsed from (0 for an empty scene, 1 for a single leaf).
    pub fn node_count(&self) -> usize {
        self.binary_nodes
    }

    /// Number of wide interior nodes and of leaf blocks, and the
    /// memory of both in bytes.
    pub fn wide_stats(&self) -> (usize, usize, usize) {
        (
            self.nodes.len(),
            self.blocks.len(),
            self.nodes.len() * std::mem::size_of::<Node>()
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
        self.query::<false>(ray)
    }

    /// Any hit with `t ∈ (0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        debug_assert_eq!(shapes.len(), self.prims, "BVH built over other shapes");
        self.query::<true>(ray).is_some()
    }

    #[inline(always)]
    fn query<const ANY: bool>(&self, ray: &Ray) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is only set when the CPU has AVX2 and FMA.
            return unsafe { self.query_avx2::<ANY>(ray) };
        }
        self.query_portable::<ANY>(ray)
    }

    /// The portable traversal, out of line like [`Bvh::query_avx2`]:
    /// inlined, its stack and spills made every caller's frame large
    /// (`Scene::intersect`, `Scene::visible`) even when AVX2 is used.
    #[inline(never)]
    fn query_portable<const ANY: bool>(&self, ray: &Ray) -> Option<Hit> {
        self.query_with::<ANY, false>(ray)
    }

    /// The traversal compiled for AVX2 and FMA (`AVX`: the 8-lane box
    /// test). Rust never fuses a multiply and an add on its own, so the
    /// triangle test's arithmetic, and its bits, stay those of the
    /// portable build.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn query_avx2<const ANY: bool>(&self, ray: &Ray) -> Option<Hit> {
        self.query_with::<ANY, true>(ray)
    }

    #[inline(always)]
    fn query_with<const ANY: bool, const AVX: bool>(&self, ray: &Ray) -> Option<Hit> {
        if (WIDTH - 1) * self.levels < STACK_TINY {
            self.traverse::<ANY, AVX, STACK_TINY>(ray)
        } else if (WIDTH - 1) * self.levels < STACK_SMALL {
            self.traverse::<ANY, AVX, STACK_SMALL>(ray)
        } else {
            self.traverse::<ANY, AVX, STACK>(ray)
        }
    }

    /// Asks the cache for the node or first leaf block of `c` (a child
    /// pushed for later: its fetch overlaps the nearer subtree's work).
    #[inline(always)]
    fn prefetch(&self, c: ChildRef) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (p, bytes) = if c & LEAF_BIT == 0 {
                let p = self.nodes.as_ptr().wrapping_add(c as usize);
                (p as *const i8, std::mem::size_of::<Node>())
            } else {
                let (first, count) = leaf_blocks(c);
                let p = self.blocks.as_ptr().wrapping_add(first);
                (p as *const i8, count.min(3) * std::mem::size_of::<Block>())
            };
            // Every cache line the node or the leaf's first three blocks
            // touch (a block of 160 bytes, 16-aligned, touches three).
            for line in 0..bytes.div_ceil(64) {
                // SAFETY: prefetching has no effect on memory; any address
                // is allowed.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line)) };
            }
        }
    }

    /// The traversal loop; `ANY` returns at the first hit found; `AVX`:
    /// the box test with AVX (only in [`Bvh::query_avx2`]). `N` > `WIDTH
    /// − 1` times the number of wide levels bounds the stack.
    #[inline(always)]
    fn traverse<const ANY: bool, const AVX: bool, const N: usize>(&self, ray: &Ray) -> Option<Hit> {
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
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `AVX` is only set inside `query_avx2`.
                let (te, mask) = if AVX {
                    unsafe { q.enter_avx(node, best.t) }
                } else {
                    q.enter(node, best.t)
                };
                #[cfg(not(target_arch = "x86_64"))]
                let (te, mask) = q.enter(node, best.t);
                let mut hits = mask & node.used;
                if hits != 0 {
                    if hits & (hits - 1) == 0 {
                        cur = node.child[hits.trailing_zeros() as usize];
                        continue;
                    }
                    // An any-hit query visits every child met within
                    // `t_max` until a hit, whatever the order (`best.t`
                    // stays `t_max`, and any hit ends it with the same
                    // answer): no sort, push all but the highest lane.
                    if ANY {
                        let last = 31 - hits.leading_zeros();
                        hits &= !(1 << last);
                        while hits != 0 {
                            let l = hits.trailing_zeros() as usize;
                            hits &= hits - 1;
                            let c = node.child[l];
                            if self.prefetches {
                                self.prefetch(c);
                            }
                            stack[sp] = (c, te[l]);
                            sp += 1;
                        }
                        cur = node.child[last as usize];
                        continue;
                    }
                    // Two or more children: sort by entry distance (far
                    // first), push all but the nearest, visit it.
                    let mut order = [(0.0f32, 0u32); WIDTH];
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
                        if self.prefetches {
                            self.prefetch(c);
                        }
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
    // Unused lanes are not masked out: they repeat lane 0's triangle
    // (`Block::new`), so they hit exactly where lane 0 does, and their id
    // (`EMPTY`) loses every tie to lane 0's (offered first): they never
    // change `best` nor `found`.
    let on_edge = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero);
    let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
    let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
    let det = u + v + w;
    let t_scaled = u * (sz * a.2) + v * (sz * bb.2) + w * (sz * c.2);
    let inv_det = Vec4::ONE / det;
    let t = t_scaled * inv_det;
    let t_max = Vec4::splat(ray.t_max);
    let ok = !on_edge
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
    let edge = on_edge.bitmask();
    if edge != 0 {
        found |= edge_lanes(b, ray, tri, best, any, edge);
    }
    found
}

/// The lanes `edge` (bit mask) of a triangle block whose f32 edge
/// function is exactly zero: the scalar test with its f64 recomputation,
/// offered to `best`; returns whether one was taken. Rare, so out of
/// line and cold: inlined, its per-axis indexing made the traversal set
/// up addresses for every ray.
#[cold]
#[inline(never)]
fn edge_lanes(
    b: &Block,
    ray: &Ray,
    tri: &TriRay,
    best: &mut Best,
    any: bool,
    mut edge: u32,
) -> bool {
    let mut found = false;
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

/// The spheres of a sphere block, one lane at a time. Kept out of line
/// (the traversal loop stays small), with the f64 sphere test inlined
/// into it. Used lanes are a prefix of the block (`Block::new`), so the
/// loop stops at the first unused one and loads only the lanes it tests
/// (a scene's few spheres often share a block with three empty lanes).
#[inline(never)]
fn sphere_block(b: &Block, ray: &Ray, best: &mut Best, any: bool) -> bool {
    let mut found = false;
    for l in 0..4 {
        let id = b.ids[l];
        if id == EMPTY {
            break;
        }
        let c = crate::math::Vec3::new(b.v[0][0][l], b.v[0][1][l], b.v[0][2][l]);
        if let Some(t) = intersect_sphere(c, b.v[1][0][l], ray, ray.t_max) {
            found |= best.offer(t, id, 0.0, 0.0);
            if any && found {
                return true;
            }
        }
    }
    found
}
