//! The binary SAH builder behind the wide (8-wide) BVH: top-down, [`BINS`]
//! centroid bins on each of the three axes, SAH cost
//! `C_T + Σ_side A(side)/A(node)·N(side)` (intersection cost: one per block of
//! four primitives, `⌈N/4⌉`; traversal cost `C_T`) against the leaf cost
//! `⌈N/4⌉`. Small scenes use `C_T` = [`COST_TRAVERSAL`] and leaves of at
//! most [`MAX_LEAF`] primitives; scenes of at least [`LARGE`] primitives,
//! whose tree outgrows the L2 cache so that a node visit is mostly a cache
//! miss, use [`COST_TRAVERSAL_LARGE`] and [`MAX_LEAF_LARGE`] (fewer
//! levels, larger leaves; measured in the README's `bench rays`
//! section). Below depth [`MEDIAN_DEPTH`] splits fall back to the object
//! median, so the depth (and the traversal stack) stays bounded. The binary tree is then collapsed into wide nodes
//! (`super::wide`).

use crate::geometry::{Aabb, Shape};
use crate::math::Vec3;

/// Number of centroid bins per axis.
pub const BINS: usize = 32;
/// Largest leaf (scenes of fewer than [`LARGE`] primitives).
pub const MAX_LEAF: usize = 4;
/// Largest leaf in scenes of at least [`LARGE`] primitives (with spheres
/// and triangles mixed at most 7 blocks: within `wide::MAX_BLOCKS`).
pub const MAX_LEAF_LARGE: usize = 24;
/// Primitives from which the large-scene parameters apply.
pub const LARGE: usize = 1 << 16;
/// Traversal cost relative to one block test in scenes of at least [`LARGE`]
/// primitives.
pub const COST_TRAVERSAL_LARGE: f32 = 4.0;
/// Primitives tested at once (one leaf block).
const LANES: u32 = 4;
/// Traversal cost relative to one block test (scenes of fewer than
/// [`LARGE`] primitives).
pub const COST_TRAVERSAL: f32 = 1.0;
/// Depth from which nodes are split at the object median.
pub const MEDIAN_DEPTH: usize = 48;

/// A node of the binary tree: bounds; interior (`count == 0`): `offset` =
/// right child, the left child is the next node; leaf: primitives
/// `offset .. offset + count` of the leaf order.
#[derive(Clone, Copy, Debug)]
pub(super) struct BinNode {
    pub(super) bounds: Aabb,
    pub(super) offset: u32,
    pub(super) count: u32,
}

/// The binary tree: nodes in depth-first order (left child follows its
/// parent), the shape index of every primitive in leaf order, and the
/// deepest leaf's depth (root = 0).
pub(super) struct BinaryTree {
    pub(super) nodes: Vec<BinNode>,
    pub(super) order: Vec<u32>,
    pub(super) depth: usize,
}

/// Leaf-size limit and traversal cost of one build.
#[derive(Clone, Copy)]
struct Params {
    max_leaf: usize,
    cost_traversal: f32,
}

impl Params {
    fn for_size(n: usize) -> Params {
        if n >= LARGE {
            Params {
                max_leaf: MAX_LEAF_LARGE,
                cost_traversal: COST_TRAVERSAL_LARGE,
            }
        } else {
            Params {
                max_leaf: MAX_LEAF,
                cost_traversal: COST_TRAVERSAL,
            }
        }
    }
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

impl BinaryTree {
    pub(super) fn build(shapes: &[Shape]) -> BinaryTree {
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
        let mut tree = BinaryTree {
            nodes: Vec::with_capacity(2 * shapes.len()),
            order: (0..shapes.len() as u32).collect(),
            depth: 0,
        };
        if !shapes.is_empty() {
            let mut refs = std::mem::take(&mut tree.order);
            tree.build_node(&info, Params::for_size(shapes.len()), &mut refs, 0, 0);
            tree.order = refs;
        }
        tree
    }

    /// Builds the subtree over `refs` (prims `first ..` in leaf order) and
    /// returns its node index.
    fn build_node(
        &mut self,
        info: &[BuildPrim],
        par: Params,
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
        self.nodes.push(BinNode {
            bounds,
            offset: first as u32,
            count: refs.len() as u32,
        });
        self.depth = self.depth.max(depth);

        let mid = match choose_split(info, par, refs, &bounds, &cbounds, depth) {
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
        self.build_node(info, par, left, first, depth + 1);
        let r = self.build_node(info, par, right, first + mid, depth + 1);
        self.nodes[index].offset = r;
        self.nodes[index].count = 0;
        index as u32
    }
}

/// Intersection cost of `n` primitives: the number of SIMD blocks of
/// [`LANES`] they fill (a block's four tests run at once).
#[inline]
fn blocks(n: u32) -> f32 {
    n.div_ceil(LANES) as f32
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
fn choose_split(
    info: &[BuildPrim],
    par: Params,
    refs: &[u32],
    bounds: &Aabb,
    cb: &Aabb,
    depth: usize,
) -> Split {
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
        return if n <= par.max_leaf {
            Split::Leaf
        } else {
            Split::Median { axis: widest }
        };
    }
    if depth >= MEDIAN_DEPTH && n > par.max_leaf {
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
                rb.surface_area() * blocks(rc)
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
            let cost = lb.surface_area() * blocks(lc) + right_cost[i];
            if cost < best_cost {
                best_cost = cost;
                best = Some((axis, i));
            }
        }
    }
    let Some((axis, bin)) = best else {
        return if n <= par.max_leaf {
            Split::Leaf
        } else {
            Split::Median { axis: widest }
        };
    };
    if n <= par.max_leaf {
        let area = bounds.surface_area();
        let split_cost = if area > 0.0 {
            par.cost_traversal + best_cost / area
        } else {
            f32::INFINITY
        };
        if !(split_cost < blocks(n as u32)) {
            return Split::Leaf;
        }
    }
    Split::Bin { axis, bin }
}
