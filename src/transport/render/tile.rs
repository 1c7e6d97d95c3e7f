//! One tile of one pass: the tile's accumulators (`TileAcc`: its own
//! pixels' eye-side sums, its splats bucketed by destination tile), the
//! `Sink` that fills them from `sample_pixel`, and `RenderContext::
//! render_tile`, shared by the pass-major and the tile-major loops.

use super::covariance::CovLayout;
use super::pyramid::{add_term, add_value, PyrSum, NO_SLOT};
use super::{add, ClassSplat, TILE_ROWS};
use crate::math::Rgb;
use crate::rng::Sampler;
use crate::transport::bdpt::{sample_pixel_part, Part, Plan, Scratch, Sink};
use crate::transport::strategy::Strategy;

/// A pyramid contribution of a light-side strategy (to a pixel of any
/// tile): unweighted value, MIS weight, and `at` = pixel within the
/// destination tile × slots + slot (the pyramid sums' index / stride).
/// The weighted value `value · weight` is recomputed where it is added
/// (the same product, so the same bits), and with the pyramid these
/// splats also carry the film's splats: 20 bytes per splat instead of
/// 32 + 16 (the tile-major loop keeps every pass's, `tile_major`).
#[derive(Clone, Copy)]
pub(super) struct PyrSplat {
    pub(super) value: Rgb,
    pub(super) weight: f32,
    pub(super) at: u32,
}

impl PyrSplat {
    /// Checks that `at` fits in 32 bits for tiles of `tile_pixels` pixels
    /// and `slots` slots (a width of about 16 million / slots pixels).
    ///
    /// # Panics
    /// If it does not, with the sizes.
    pub(super) fn check_index(tile_pixels: usize, slots: usize) {
        assert!(
            (tile_pixels as u64) * (slots as u64) <= u32::MAX as u64,
            "the pyramid's splat index overflows: {tile_pixels} pixels per tile × {slots} strategies"
        );
    }

    /// (pixel within the tile, slot).
    #[inline]
    pub(super) fn pixel_slot(&self, slots: usize) -> (usize, u16) {
        let at = self.at as usize;
        (at / slots, (at % slots) as u16)
    }
}

/// A light-side strategy's second-moment term (`Sink::second_moment`):
/// slot, pixel within the destination tile, term.
#[derive(Clone, Copy)]
pub(super) struct OracleSplat {
    pub(super) slot: u16,
    pub(super) pixel: u32,
    pub(super) m2: [f64; 3],
}

/// What one tile of one pass produced. The buffers live across passes
/// (cleared, capacity kept), so that a pass allocates nothing once the
/// first passes have grown them.
#[derive(Default)]
pub(super) struct TileAcc {
    /// Eye-side sums of the tile's own pixels, weighted.
    pub(super) own: Vec<[f64; 3]>,
    /// Splats by destination tile: (pixel within that tile, weighted).
    pub(super) splats: Vec<Vec<(u32, Rgb)>>,
    /// Pyramid splats by destination tile. The tile's own pixels' eye-side
    /// strategies are accumulated in place (`TileSink::pyramid`).
    pub(super) pyramid_splats: Vec<Vec<PyrSplat>>,
    /// Second-moment splats by destination tile (with the oracle).
    pub(super) oracle_splats: Vec<Vec<OracleSplat>>,
    /// With path classes: eye-side sums per own pixel and class, and the
    /// class splats by destination tile (`classes`).
    pub(super) class_own: Vec<[f64; 3]>,
    pub(super) class_splats: Vec<Vec<ClassSplat>>,
    /// With per-length images: the same per own pixel and length n − 2.
    pub(super) length_own: Vec<[f64; 3]>,
    pub(super) length_splats: Vec<Vec<ClassSplat>>,
    pub(super) nonfinite: u64,
    pub(super) rays: u64,
}

/// One tile's accumulators and path buffers, kept across passes.
#[derive(Default)]
pub(super) struct TileWork {
    pub(super) acc: TileAcc,
    pub(super) scratch: Scratch,
}

impl TileAcc {
    /// Empties the buffers for a new pass of a tile of `pixels` pixels in
    /// an image of `tiles` tiles.
    fn clear(&mut self, pixels: usize, tiles: usize) {
        self.own.clear();
        self.own.resize(pixels, [0.0; 3]);
        self.splats.resize_with(tiles, Vec::new);
        self.splats.iter_mut().for_each(Vec::clear);
        self.pyramid_splats.resize_with(tiles, Vec::new);
        self.pyramid_splats.iter_mut().for_each(Vec::clear);
        self.oracle_splats.resize_with(tiles, Vec::new);
        self.oracle_splats.iter_mut().for_each(Vec::clear);
        self.nonfinite = 0;
        self.rays = 0;
    }
}

struct TileSink<'a> {
    acc: &'a mut TileAcc,
    own_index: usize,
    /// Pixels per (full) tile: a splat to pixel p goes to tile
    /// p / tile_pixels.
    tile_pixels: usize,
    /// With the pyramid: the tile's pyramid sums (empty in a
    /// `Part::Splats` pass, which only splats) and the slots.
    pyramid_on: bool,
    pyramid: &'a mut [PyrSum],
    slot_of: &'a [u16],
    slots: usize,
    stride: usize,
    /// Path classes K (0: no split).
    classes: usize,
    /// Lengths of the per-length film (0: none).
    lengths: usize,
    /// The tile's in-pass covariance sums (empty without them).
    cov: &'a mut [PyrSum],
    cov_film: &'a CovLayout,
}

impl TileSink<'_> {
    /// The film's weighted value `weighted` of strategy `st` to the
    /// per-length film (when it has one).
    #[inline]
    fn add_to_length(&mut self, st: Strategy, dest: Option<(usize, u32)>, weighted: Rgb) {
        if self.lengths > 0 {
            let (l, own) = (self.lengths, self.own_index);
            self.acc.add_length(l, st.n(), own, dest, weighted);
        }
    }
}

impl Sink for TileSink<'_> {
    /// `add`, and the film's value (the weighted contribution, when the
    /// film gets it) to its class.
    fn add_in_class(
        &mut self,
        class: usize,
        st: Strategy,
        splat: Option<u32>,
        value: Rgb,
        weight: f64,
    ) {
        self.add(st, splat, value, weight);
        let weighted = value * weight as f32;
        if !value.is_finite() || !weighted.is_finite() || weight == 0.0 || weighted == Rgb::ZERO {
            return;
        }
        let dest = splat.map(|p| {
            let p = p as usize;
            (p / self.tile_pixels, (p % self.tile_pixels) as u32)
        });
        let (k, own) = (self.classes, self.own_index);
        self.acc.add_class(k, class, own, dest, weighted);
    }

    fn second_moment(&mut self, st: Strategy, splat: Option<u32>, m2: [f64; 3]) {
        if !m2.iter().all(|x| x.is_finite()) {
            self.acc.nonfinite += 1;
            return;
        }
        let slot = self.slot_of[st.index()];
        if slot == NO_SLOT || m2 == [0.0; 3] {
            return;
        }
        match splat {
            Some(p) => {
                let p = p as usize;
                let (t, pixel) = (p / self.tile_pixels, (p % self.tile_pixels) as u32);
                self.acc.oracle_splats[t].push(OracleSplat { slot, pixel, m2 });
            }
            None => {
                let idx = (self.own_index * self.slots + slot as usize) * self.stride + 2;
                add_term(&mut self.pyramid[idx], m2);
            }
        }
    }

    /// Exact zeros are not stored: adding ±0 to a sum that starts at +0
    /// and only receives finite values never changes its bits.
    /// Pilot-based rules have no pyramid (`render` refuses it).
    fn add_rgb(&mut self, _st: Strategy, splat: Option<u32>, value: Rgb, weighted: Rgb) {
        if !value.is_finite() || !weighted.is_finite() {
            self.acc.nonfinite += 1;
            return;
        }
        debug_assert!(!self.pyramid_on);
        if weighted == Rgb::ZERO {
            return;
        }
        let dest = splat.map(|p| {
            let p = p as usize;
            (p / self.tile_pixels, (p % self.tile_pixels) as u32)
        });
        self.add_to_length(_st, dest, weighted);
        match dest {
            Some((t, pixel)) => self.acc.splats[t].push((pixel, weighted)),
            None => add(&mut self.acc.own[self.own_index], weighted),
        }
    }

    fn add(&mut self, st: Strategy, splat: Option<u32>, value: Rgb, weight: f64) {
        let weighted = value * weight as f32;
        if !value.is_finite() || !weighted.is_finite() {
            self.acc.nonfinite += 1;
            return;
        }
        if value == Rgb::ZERO {
            return;
        }
        let dest = splat.map(|p| {
            let p = p as usize;
            (p / self.tile_pixels, (p % self.tile_pixels) as u32)
        });
        if self.pyramid_on {
            let slot = self.slot_of[st.index()];
            let v = [value, weighted];
            match dest {
                Some((t, pixel)) => {
                    if weighted != Rgb::ZERO {
                        self.add_to_length(st, dest, weighted);
                    }
                    // The film's splat too: `merge_into` adds `weighted`
                    // to the film from here, in the same order.
                    self.acc.pyramid_splats[t].push(PyrSplat {
                        value,
                        weight: weight as f32,
                        at: pixel * self.slots as u32 + slot as u32,
                    });
                    return;
                }
                None => {
                    let idx = (self.own_index * self.slots + slot as usize) * self.stride;
                    for (acc, v) in self.pyramid[idx..idx + 2].iter_mut().zip(v) {
                        add_value(acc, v.to_array());
                    }
                    if !self.cov.is_empty() {
                        self.cov_film
                            .add_eye(self.cov, self.own_index, slot, weighted);
                    }
                }
            }
        }
        if weight == 0.0 || weighted == Rgb::ZERO {
            return;
        }
        self.add_to_length(st, dest, weighted);
        match dest {
            Some((t, pixel)) => self.acc.splats[t].push((pixel, weighted)),
            None => add(&mut self.acc.own[self.own_index], weighted),
        }
    }
}

/// Asks the CPU to bring `sums` into the cache. The pyramid sums of one
/// pixel (kilobytes, out of hundreds of MB) are read and written at
/// scattered offsets during its sample, each a cache miss that stalls the
/// worker; fetched one pixel ahead they arrive while the previous pixel
/// renders.
#[inline]
fn prefetch(sums: &[PyrSum]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        let bytes = std::mem::size_of_val(sums);
        let start = sums.as_ptr() as *const i8;
        // One hint per 64-byte cache line, the last byte's line included.
        for off in (0..bytes).step_by(64).chain(bytes.checked_sub(1)) {
            // SAFETY: a prefetch is only a hint: it never faults and
            // changes no memory; the address is inside `sums` anyway.
            unsafe { _mm_prefetch::<_MM_HINT_T1>(start.wrapping_add(off)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = sums;
}

/// What every tile of every pass of one render shares.
pub(super) struct RenderContext<'a> {
    pub(super) plan: &'a Plan<'a>,
    pub(super) seed: u64,
    pub(super) w: u32,
    pub(super) h: u32,
    pub(super) ntiles: usize,
    pub(super) slot_of: &'a [u16],
    pub(super) slots: usize,
    pub(super) stride: usize,
    pub(super) classes: usize,
    pub(super) lengths: usize,
    pub(super) pyramid_on: bool,
    pub(super) cov_film: &'a CovLayout,
}

impl RenderContext<'_> {
    /// Pixels of (full) tiles.
    pub(super) fn tile_pixels(&self) -> usize {
        (TILE_ROWS * self.w) as usize
    }

    /// Pass `pass` of tile `t`, the strategies of `part`: every pixel's
    /// sample, eye-side sums into `work`, `pyramid` (the tile's pyramid
    /// sums) and `cov` (its covariance sums), splats bucketed by
    /// destination. Not inlined, so that profiles name it.
    #[inline(never)]
    pub(super) fn render_tile(
        &self,
        pass: u32,
        t: usize,
        work: &mut TileWork,
        pyramid: &mut [PyrSum],
        cov: &mut [PyrSum],
        part: Part,
    ) {
        let (w, h) = (self.w, self.h);
        let t = t as u32;
        let (y0, y1) = (t * TILE_ROWS, ((t + 1) * TILE_ROWS).min(h));
        let TileWork { acc, scratch } = work;
        acc.clear(((y1 - y0) * w) as usize, self.ntiles);
        if self.classes > 0 {
            acc.clear_classes(((y1 - y0) * w) as usize, self.ntiles, self.classes);
        }
        if self.lengths > 0 {
            acc.clear_lengths(((y1 - y0) * w) as usize, self.ntiles, self.lengths);
        }
        let block = self.slots * self.stride;
        for py in y0..y1 {
            for px in 0..w {
                let pixel = py * w + px;
                let mut sampler = Sampler::new(&[self.seed, pass as u64, pixel as u64]);
                let own_index = ((py - y0) * w + px) as usize;
                if let Some(next) = pyramid.get((own_index + 1) * block..(own_index + 2) * block) {
                    prefetch(next);
                }
                let mut sink = TileSink {
                    acc: &mut *acc,
                    own_index,
                    tile_pixels: self.tile_pixels(),
                    pyramid_on: self.pyramid_on,
                    pyramid: &mut *pyramid,
                    slot_of: self.slot_of,
                    slots: self.slots,
                    stride: self.stride,
                    classes: self.classes,
                    lengths: self.lengths,
                    cov: &mut *cov,
                    cov_film: self.cov_film,
                };
                acc.rays +=
                    sample_pixel_part(self.plan, &mut sampler, px, py, scratch, &mut sink, part);
            }
        }
    }
}
