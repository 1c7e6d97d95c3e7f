//! The 8-wide layout of the BVH and the collapse of the binary SAH tree
//! into it.
//!
//! A [`Node`] holds the boxes of up to [`WIDTH`] = 8 children in SIMD
//! lanes (two `Vec4` per axis and bound, one AVX register; 256 bytes,
//! four cache lines) and one [`ChildRef`] word per child. Collapse:
//! starting from a binary node's two children, the interior child of
//! largest surface area is replaced by its own two children until eight
//! children are reached or all are leaves. (Measured against 4-wide
//! nodes: fewer levels, so fewer dependent cache misses per ray.)
//!
//! Leaves: the primitives of a binary leaf, in blocks of four lanes
//! ([`Block`], 160 bytes): triangles as three vertices per lane (SoA), or
//! spheres as centre and radius per lane; a block holds one kind only;
//! unused lanes carry [`EMPTY`] as id and repeat lane 0's primitive.

use glam::Vec4;

use super::build::BinaryTree;
use crate::geometry::Shape;

/// Flag in a block lane's id marking a sphere.
pub(super) const SPHERE_BIT: u32 = 1 << 31;
/// Id of an unused block lane.
pub(super) const EMPTY: u32 = u32::MAX;
/// Flag of a [`ChildRef`] that is a leaf.
pub(super) const LEAF_BIT: u32 = 1 << 31;
/// Bits of a leaf [`ChildRef`] that hold its first block.
const BLOCK_BITS: u32 = 28;
/// Most blocks in one leaf (the 3 bits above `BLOCK_BITS`).
const MAX_BLOCKS: usize = 8;
// A leaf of triangles and spheres takes at most ⌈N/4⌉ + 1 blocks.
const _: () = assert!(super::build::MAX_LEAF_LARGE.div_ceil(4) < MAX_BLOCKS);

/// A child: an interior node index, or `LEAF_BIT | (blocks − 1) << 28 |
/// first block`.
pub(super) type ChildRef = u32;

/// Blocks `first .. first + count` of a leaf reference.
#[inline(always)]
pub(super) fn leaf_blocks(c: ChildRef) -> (usize, usize) {
    let first = (c & ((1 << BLOCK_BITS) - 1)) as usize;
    let count = ((c & !LEAF_BIT) >> BLOCK_BITS) as usize + 1;
    (first, count)
}

/// SIMD groups of four children per node.
pub(super) const HALVES: usize = 2;
/// Children per node.
pub const WIDTH: usize = 4 * HALVES;

/// Up to [`WIDTH`] children's boxes, lanes = children: child `l`'s bound
/// on `axis` in `lo[axis][l / 4]` lane `l % 4` (and `hi`); lanes `n ..`
/// are unused (zero boxes, masked out by the traversal). Aligned to 64
/// bytes (a cache line; 8 children: 256 bytes, four lines).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Node {
    pub(super) lo: [[Vec4; HALVES]; 3],
    pub(super) hi: [[Vec4; HALVES]; 3],
    pub(super) child: [ChildRef; WIDTH],
    /// Lane mask of the used children (bit k: child k).
    pub(super) used: u32,
}

/// Four primitives of one kind, lanes = primitives: triangle vertex `k`,
/// axis `a` in `v[k][a]`; a sphere's centre in `v[0]`, radius in
/// `v[1][0]`. `ids`: index into the shapes (`| SPHERE_BIT` for spheres),
/// [`EMPTY`] for unused lanes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(super) struct Block {
    pub(super) v: [[Vec4; 3]; 3],
    pub(super) ids: [u32; 4],
}

impl Block {
    /// The triangle of lane `l` (a triangle block).
    #[inline]
    pub(super) fn triangle(&self, l: usize) -> [crate::math::Vec3; 3] {
        let p =
            |k: usize| crate::math::Vec3::new(self.v[k][0][l], self.v[k][1][l], self.v[k][2][l]);
        [p(0), p(1), p(2)]
    }

    fn new(shapes: &[Shape], ids: &[u32]) -> Block {
        let mut b = Block {
            v: [[Vec4::ZERO; 3]; 3],
            ids: [EMPTY; 4],
        };
        for l in 0..4 {
            // Unused lanes repeat lane 0: finite values that hit where
            // lane 0 does and lose its tie (`bvh::intersect_block`).
            let id = ids.get(l).copied();
            let (verts, tag) = match &shapes[id.unwrap_or(ids[0]) as usize] {
                Shape::Triangle { p, .. } => (*p, 0),
                Shape::Sphere { center, radius } => (
                    [
                        *center,
                        crate::math::Vec3::new(*radius, 0.0, 0.0),
                        crate::math::Vec3::ZERO,
                    ],
                    SPHERE_BIT,
                ),
            };
            for (k, p) in verts.iter().enumerate() {
                for a in 0..3 {
                    b.v[k][a][l] = p[a];
                }
            }
            if let Some(id) = id {
                b.ids[l] = id | tag;
            }
        }
        b
    }
}

/// The wide tree: interior nodes (root = 0 unless the root is a leaf),
/// leaf blocks, the root reference and the number of wide levels.
pub(super) struct WideTree {
    pub(super) nodes: Vec<Node>,
    pub(super) blocks: Vec<Block>,
    pub(super) root: ChildRef,
    pub(super) levels: usize,
}

impl WideTree {
    pub(super) fn collapse(tree: &BinaryTree, shapes: &[Shape]) -> WideTree {
        let mut w = WideTree {
            nodes: Vec::with_capacity(tree.nodes.len() / 2),
            blocks: Vec::with_capacity(shapes.len() / 2),
            root: 0,
            levels: 0,
        };
        if !tree.nodes.is_empty() {
            w.root = w.child(tree, shapes, 0, 1);
        }
        w
    }

    /// The reference of binary node `b` (at wide level `level`), built.
    fn child(&mut self, tree: &BinaryTree, shapes: &[Shape], b: usize, level: usize) -> ChildRef {
        let node = &tree.nodes[b];
        if node.count > 0 {
            return self.leaf(tree, shapes, node.offset as usize, node.count as usize);
        }
        let index = self.nodes.len();
        self.nodes.push(Node {
            lo: [[Vec4::ZERO; HALVES]; 3],
            hi: [[Vec4::ZERO; HALVES]; 3],
            child: [0; WIDTH],
            used: 0,
        });
        self.fill(tree, shapes, b, index, level);
        index as u32
    }

    /// Fills node `index` with the (up to [`WIDTH`]) children that binary node
    /// `b` collapses to. The nodes and leaf blocks of all children are
    /// allocated before any grandchild, so that siblings, which one
    /// traversal step tests and visits in turn, lie side by side.
    fn fill(&mut self, tree: &BinaryTree, shapes: &[Shape], b: usize, index: usize, level: usize) {
        self.levels = self.levels.max(level);
        let mut kids = vec![b + 1, tree.nodes[b].offset as usize];
        while kids.len() < WIDTH {
            let widest = (0..kids.len())
                .filter(|&k| tree.nodes[kids[k]].count == 0)
                .max_by(|&x, &y| {
                    let a = |k: usize| tree.nodes[kids[k]].bounds.surface_area();
                    a(x).total_cmp(&a(y))
                });
            let Some(k) = widest else { break };
            let n = kids[k];
            kids[k] = n + 1;
            kids.push(tree.nodes[n].offset as usize);
        }
        let mut inner = Vec::new();
        for (l, &k) in kids.iter().enumerate() {
            let kid = &tree.nodes[k];
            let c = if kid.count > 0 {
                self.leaf(tree, shapes, kid.offset as usize, kid.count as usize)
            } else {
                self.nodes.push(self.nodes[index]);
                inner.push((k, self.nodes.len() - 1));
                (self.nodes.len() - 1) as u32
            };
            let n = &mut self.nodes[index];
            n.child[l] = c;
            for a in 0..3 {
                n.lo[a][l / 4][l % 4] = kid.bounds.min[a];
                n.hi[a][l / 4][l % 4] = kid.bounds.max[a];
            }
        }
        self.nodes[index].used = (1 << kids.len()) - 1;
        for (k, i) in inner {
            self.fill(tree, shapes, k, i, level + 1);
        }
    }

    /// A leaf over primitives `first .. first + count` of the leaf order:
    /// triangle blocks, then sphere blocks.
    fn leaf(
        &mut self,
        tree: &BinaryTree,
        shapes: &[Shape],
        first: usize,
        count: usize,
    ) -> ChildRef {
        let ids = &tree.order[first..first + count];
        let is_tri = |&&i: &&u32| matches!(shapes[i as usize], Shape::Triangle { .. });
        let tris: Vec<u32> = ids.iter().filter(is_tri).copied().collect();
        let sphs: Vec<u32> = ids.iter().filter(|i| !is_tri(i)).copied().collect();
        let start = self.blocks.len();
        for group in tris.chunks(4).chain(sphs.chunks(4)) {
            self.blocks.push(Block::new(shapes, group));
        }
        let n = self.blocks.len() - start;
        assert!(
            n <= MAX_BLOCKS && start < 1 << BLOCK_BITS,
            "BVH leaf of {n} blocks at block {start}: too large"
        );
        LEAF_BIT | ((n as u32 - 1) << BLOCK_BITS) | start as u32
    }
}
