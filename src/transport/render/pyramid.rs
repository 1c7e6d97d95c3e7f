//! The pyramid film: per-pixel sums of every strategy C[i,j] (unweighted,
//! weighted and, with the oracle, the second-moment estimate), kept per
//! row tile of the render, and their conversion to images.
//!
//! The sums are f64 ([`PyrSum`], 24 bytes per accumulator: 48 bytes per
//! pixel per strategy, 72 with the oracle). f32 sums would halve that, but
//! their rounding shows: the zero-variance strategies of
//! `tests/it/furnace.rs` then miss their closed form by 1e-9 at t ≈ 12.
//! The tile-major render (`tile_major`) keeps them only for the tiles in
//! flight (`PyramidFilm::layout`); `PyramidFilm::new` (full frame) is for
//! the pass-major loop.

use rayon::prelude::*;

use super::TILE_ROWS;
use crate::image::Image;
use crate::transport::bdpt::Plan;
use crate::transport::strategy::Strategy;

/// Where the pyramid of one render is accumulated. Strategies the plan
/// never evaluates (C[i,−1] with a pinhole camera) get no slot and come
/// out as zero images. Each tile owns the sums of its own pixels,
/// pixel-major: `[(pixel_in_tile · slots + slot) · stride + k]` (k: 0
/// unweighted, 1 weighted, 2 oracle second moment; stride 2, or 3 with the
/// oracle), so that a worker adds its eye-side contributions in place and
/// one pixel's strategies share cache lines.
pub(super) struct PyramidFilm {
    /// Slot of each strategy of `pyramid_strategies`, `NO_SLOT` if none.
    pub(super) slot_of: Vec<u16>,
    pub(super) slots: usize,
    pub(super) stride: usize,
    pub(super) tiles: Vec<Vec<PyrSum>>,
}

/// One accumulator of the pyramid (RGB).
pub(super) type PyrSum = [f64; 3];

/// `acc += v` for an f32 contribution.
#[inline]
pub(super) fn add_value(acc: &mut PyrSum, v: [f32; 3]) {
    for c in 0..3 {
        acc[c] += v[c] as f64;
    }
}

/// `acc += v` for an f64 term (the oracle's second moment).
#[inline]
pub(super) fn add_term(acc: &mut PyrSum, v: [f64; 3]) {
    for c in 0..3 {
        acc[c] += v[c];
    }
}

pub(super) const NO_SLOT: u16 = u16::MAX;

impl PyramidFilm {
    /// The slots and the stride, no sums yet (`tiles` empty).
    pub(super) fn layout(plan: &Plan, strategies: &[Strategy], oracle: bool) -> Self {
        let stride = if oracle { 3 } else { 2 };
        let mut slots = 0;
        let slot_of = strategies
            .iter()
            .map(|&st| {
                if plan.needs(st) {
                    slots += 1;
                    (slots - 1) as u16
                } else {
                    NO_SLOT
                }
            })
            .collect();
        PyramidFilm {
            slot_of,
            slots,
            stride,
            tiles: Vec::new(),
        }
    }

    /// Pixels × slots × stride: the length of the sums of a tile of
    /// `pixels` pixels.
    pub(super) fn tile_len(&self, pixels: usize) -> usize {
        pixels * self.slots * self.stride
    }

    /// Sums for the tiles of `TILE_ROWS` rows of a `w` × `h` image.
    pub(super) fn new(plan: &Plan, strategies: &[Strategy], w: u32, h: u32, oracle: bool) -> Self {
        let mut film = Self::layout(plan, strategies, oracle);
        film.tiles = (0..h.div_ceil(TILE_ROWS))
            .into_par_iter()
            .with_max_len(1)
            .map(|t| {
                let rows = (h - t * TILE_ROWS).min(TILE_ROWS);
                written_zeros(film.tile_len((rows * w) as usize), [0.0f64; 3])
            })
            .collect();
        film
    }

    /// The pyramid's (name, unweighted, weighted) images and the oracle
    /// images (empty without the oracle), all zero: allocated, not yet
    /// touched, so that a strategy without a slot costs no memory.
    pub(super) fn images(
        &self,
        strategies: &[Strategy],
        w: u32,
        h: u32,
    ) -> (Vec<(String, Image, Image)>, Vec<Image>) {
        let imgs = strategies
            .iter()
            .map(|st| (st.to_string(), Image::new(w, h), Image::new(w, h)))
            .collect();
        let m2 = if self.stride == 3 {
            strategies.iter().map(|_| Image::new(w, h)).collect()
        } else {
            Vec::new()
        };
        (imgs, m2)
    }

    /// The slots in strategy order (those that have one).
    pub(super) fn used(&self) -> Vec<usize> {
        (self.slot_of.iter())
            .filter(|&&slot| slot != NO_SLOT)
            .map(|&slot| slot as usize)
            .collect()
    }

    /// For each tile of `TILE_ROWS` rows, its rows of every used
    /// strategy's images (in `used` order), one per accumulator k
    /// (unweighted, weighted, oracle): what `convert_tile` writes.
    pub(super) fn tile_rows<'a>(
        &self,
        imgs: &'a mut [(String, Image, Image)],
        m2: &'a mut [Image],
        tile_pixels: usize,
        ntiles: usize,
    ) -> Vec<TileRows<'a>> {
        let mut rows: Vec<TileRows> = (0..ntiles).map(|_| Vec::new()).collect();
        let mut m2s = m2.iter_mut().map(Some).collect::<Vec<_>>();
        m2s.resize_with(imgs.len(), || None);
        for (k, ((_, u, wt), m)) in imgs.iter_mut().zip(m2s).enumerate() {
            if self.slot_of[k] == NO_SLOT {
                continue;
            }
            let mut chunks = vec![
                u.data.chunks_mut(tile_pixels),
                wt.data.chunks_mut(tile_pixels),
            ];
            chunks.extend(m.map(|m| m.data.chunks_mut(tile_pixels)));
            for row in rows.iter_mut() {
                row.push(chunks.iter_mut().map(|c| c.next().unwrap()).collect());
            }
        }
        rows
    }

    /// Converts to (name, unweighted, weighted) images and the oracle
    /// images (empty without the oracle), tiles in parallel, freeing each
    /// tile's sums once copied (the peak memory stays that of the sums and
    /// the images).
    pub(super) fn into_images(
        self,
        strategies: &[Strategy],
        w: u32,
        h: u32,
        scale: f64,
    ) -> (Vec<(String, Image, Image)>, Vec<Image>) {
        let (mut imgs, mut m2) = self.images(strategies, w, h);
        let used = self.used();
        let tile_pixels = (TILE_ROWS * w) as usize;
        let rows = self.tile_rows(&mut imgs, &mut m2, tile_pixels, self.tiles.len());
        let (slots, stride) = (self.slots.max(1), self.stride);
        rows.into_par_iter()
            .zip(self.tiles.into_par_iter())
            .with_max_len(1)
            .for_each(|(mut out, sums)| convert_tile(&mut out, &sums, &used, slots, stride, scale));
        (imgs, m2)
    }
}

/// One tile's rows of the pyramid images: per used slot, one row per
/// accumulator.
pub(super) type TileRows<'a> = Vec<Vec<&'a mut [[f32; 3]]>>;

/// Copies one tile's pyramid sums, scaled, into its rows of the images
/// (`out`: per slot of `used`, one row per accumulator). Not inlined, so
/// that profiles name it.
#[inline(never)]
pub(super) fn convert_tile(
    out: &mut [Vec<&mut [[f32; 3]]>],
    sums: &[PyrSum],
    used: &[usize],
    slots: usize,
    stride: usize,
    scale: f64,
) {
    // Pixel-major reads follow the layout (sequential memory).
    for (q, px) in sums.chunks_exact(stride * slots).enumerate() {
        for (o, &slot) in out.iter_mut().zip(used) {
            for (k, row) in o.iter_mut().enumerate() {
                row[q] = scaled(px[stride * slot + k], scale);
            }
        }
    }
}

/// `len` zero sums, written rather than allocated zeroed. A zeroed
/// allocation of this size is fresh pages that the kernel maps on first
/// touch; the first touch of a sum `+=` is a read, which maps the shared
/// zero page, and the write right after it is a copy-on-write fault whose
/// TLB flush interrupts every other core running the render (perf, 2
/// threads: 27% of all samples in `native_write_msr` and
/// `smp_call_function_many_cond` under `do_wp_page`). Writing the zeros
/// first maps each page once, writable, with no flush.
pub(super) fn written_zeros<T: Copy>(len: usize, zero: T) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    v.resize(len, zero);
    v
}

pub(super) fn scaled(s: [f64; 3], scale: f64) -> [f32; 3] {
    [
        (s[0] * scale) as f32,
        (s[1] * scale) as f32,
        (s[2] * scale) as f32,
    ]
}
