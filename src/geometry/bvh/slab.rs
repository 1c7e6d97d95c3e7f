//! The box test of the BVH traversal: the slab test of a ray against all
//! [`WIDTH`] child boxes of a node at once, portable (SSE2, four lanes at
//! a time) and with AVX2 (eight lanes at once), giving the same bits.
//!
//! Per axis the slab distances of both bounds with a precomputed
//! reciprocal direction (zero components replaced by ±`f32::MAX`, so no
//! `0·∞` NaN arises); the nearer is the entry, the farther, widened by
//! `1 + 2γ₃` (pbrt's conservative bound), the exit, so that flat boxes
//! (axis-aligned triangles) are never missed. A child is met when its
//! entry, clamped to 0, is not beyond its exit clamped to `t_max`.

use glam::Vec4;

use super::wide::{Node, HALVES, WIDTH};
use crate::geometry::Ray;

/// `1 + 2γ₃` with `γₙ = nε/(1 − nε)`, `ε = 2⁻²⁴`.
const SLAB_WIDEN: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Per-ray slab-test constants as SIMD splats: origin and reciprocal
/// direction per axis.
pub(super) struct SlabRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
}

impl SlabRay {
    #[inline(always)]
    pub(super) fn new(ray: &Ray) -> SlabRay {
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

    /// Entry distances into the child boxes (child `l` at index `l`) and
    /// the bit mask of the children the ray meets within `[0, t_max]`,
    /// four lanes at a time. No NaN can arise: `inv` is finite.
    #[inline(always)]
    pub(super) fn enter(&self, n: &Node, t_max: f32) -> ([f32; WIDTH], u32) {
        let mut te = [0.0f32; WIDTH];
        let mut mask = 0;
        for h in 0..HALVES {
            let mut t0 = Vec4::ZERO;
            let mut t1 = Vec4::splat(t_max);
            for a in 0..3 {
                let lo = (n.lo[a][h] - self.o[a]) * self.inv[a];
                let hi = (n.hi[a][h] - self.o[a]) * self.inv[a];
                t0 = t0.max(lo.min(hi));
                t1 = t1.min(lo.max(hi) * Vec4::splat(SLAB_WIDEN));
            }
            te[4 * h..4 * h + 4].copy_from_slice(&t0.to_array());
            mask |= t0.cmple(t1).bitmask() << (4 * h);
        }
        (te, mask)
    }

    /// [`SlabRay::enter`] on all eight lanes at once with AVX: the same
    /// operations on the same operands, in the same order (`min`/`max`
    /// with the same operand order), hence the same bits.
    ///
    /// Without a `target_feature` of its own and always inlined: the AVX
    /// intrinsics inline into its caller, `Bvh::query_avx2` (AVX2 and
    /// FMA). As a function enabling AVX it stayed a call, its result
    /// passed through memory.
    ///
    /// # Safety
    /// The CPU must support AVX, and the caller must enable it (only
    /// `Bvh::query_avx2` calls it).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) unsafe fn enter_avx(&self, n: &Node, t_max: f32) -> ([f32; WIDTH], u32) {
        use std::arch::x86_64::*;
        const { assert!(HALVES == 2) };
        // SAFETY (all loads): `[Vec4; 2]` is 32 contiguous bytes; `Vec4`
        // is a 16-byte `__m128`.
        let wide = |v: &[Vec4; 2]| unsafe { _mm256_loadu_ps(v.as_ptr() as *const f32) };
        let splat =
            |v: &Vec4| unsafe { _mm256_broadcast_ps(&*(v as *const Vec4 as *const __m128)) };
        let widen = _mm256_set1_ps(SLAB_WIDEN);
        let mut t0 = _mm256_setzero_ps();
        let mut t1 = _mm256_set1_ps(t_max);
        for a in 0..3 {
            let (o, inv) = (splat(&self.o[a]), splat(&self.inv[a]));
            let lo = _mm256_mul_ps(_mm256_sub_ps(wide(&n.lo[a]), o), inv);
            let hi = _mm256_mul_ps(_mm256_sub_ps(wide(&n.hi[a]), o), inv);
            t0 = _mm256_max_ps(t0, _mm256_min_ps(lo, hi));
            t1 = _mm256_min_ps(t1, _mm256_mul_ps(_mm256_max_ps(lo, hi), widen));
        }
        let mut te = [0.0f32; WIDTH];
        // SAFETY: `te` holds eight f32.
        unsafe { _mm256_storeu_ps(te.as_mut_ptr(), t0) };
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32;
        (te, mask)
    }
}
