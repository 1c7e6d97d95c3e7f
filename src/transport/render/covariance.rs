//! The in-pass covariance of the strategies of one length
//! (`RenderSettings::covariance`, docs/estimators.md "Variance
//! decomposition"): per pixel and path length n, the estimate from the
//! spp passes of one run of
//!   Σ_{s≠s'} Cov(Y_s, Y_s')  of the run's image,
//! Y_s the weighted image w_s F_s of strategy s of length n.
//!
//! The passes of a run are independent (seed [seed, pass, pixel]), so
//! with y_s the value of strategy s in the pixel in one pass (one
//! contribution for an eye-side strategy, the sum of the pass's splats for
//! C_{n−2,0} and C_{n−1,−1}) and N passes,
//!   Ĉ_pass = (Σ_passes [(Σ_s y_s)² − Σ_s y_s²] − N (m² − Σ_s m_s²)) / (N − 1),
//! m_s the mean of y_s over the passes (the pyramid's weighted sum / N) and
//! m = Σ_s m_s, is the unbiased sample covariance summed over the pairs
//! s ≠ s'; the covariance of the N-pass mean is Ĉ_pass / N.
//!
//! Memory: **per pixel**, not per block: four RGB f64 sums per pixel and
//! length (96 bytes; 768 bytes per pixel at 9 vertices, beside the
//! pyramid's 48 per strategy, 2112 at 9 vertices): Σ_s y_s and the two
//! splatted strategies' y_s of the current pass, and the running sum of
//! (Σ_s y_s)² − Σ_s y_s². An eye-side y_s is squared as it arrives (it is
//! the strategy's only contribution to the pixel in the pass); the splats
//! and Σ_s y_s are squared once the pass is gathered (`end_pass`).

use super::pyramid::{PyrSum, PyramidFilm, NO_SLOT};
use super::TILE_ROWS;
use crate::image::Image;
use crate::math::Rgb;
use crate::transport::strategy::Strategy;

/// Sums per pixel and length: Σ_s y_s, y of C_{n−2,0}, y of C_{n−1,−1}
/// (this pass), the running sum of the cross products.
const SUMS: usize = 4;

/// Where a slot's values go: its length index n − 2 and its kind (0
/// eye-side, 1 C_{n−2,0}, 2 C_{n−1,−1}), and per length the slots.
#[derive(Clone, Default)]
pub(super) struct CovLayout {
    /// Lengths L (0: no covariance).
    lengths: usize,
    of_slot: Vec<(u16, u8)>,
    slots_of_length: Vec<Vec<usize>>,
}

/// The sums of every tile, pixel-major: `[(pixel · L + l) · 4 + k]`.
pub(super) struct CovarianceFilm {
    pub(super) layout: CovLayout,
    pub(super) tiles: Vec<Vec<PyrSum>>,
}

impl CovarianceFilm {
    /// The film of the pyramid `pyr` (of `strategies`) of a `w` × `h`
    /// image; with `on` false, empty tiles.
    pub(super) fn new(
        pyr: &PyramidFilm,
        strategies: &[Strategy],
        w: u32,
        h: u32,
        on: bool,
    ) -> CovarianceFilm {
        let layout = CovLayout::new(pyr, strategies, on);
        let tiles = (0..h.div_ceil(TILE_ROWS))
            .map(|t| {
                let rows = (h - t * TILE_ROWS).min(TILE_ROWS);
                super::written_zeros(layout.tile_len((rows * w) as usize), [0.0f64; 3])
            })
            .collect();
        CovarianceFilm { layout, tiles }
    }

    /// Per length n = 2..=max, the image of Ĉ_pass / N (module doc), from
    /// the sums and the pyramid's weighted sums of `spp` = N passes;
    /// `bessel` is N − 1 (the negative control changes it). Empty without
    /// the covariance.
    pub(super) fn images(
        &self,
        pyr: &PyramidFilm,
        w: u32,
        h: u32,
        spp: u32,
        bessel: f64,
    ) -> Vec<Image> {
        let mut out = self.layout.images(w, h);
        let tile_pixels = (TILE_ROWS * w) as usize;
        for (t, (cov, sums)) in self.tiles.iter().zip(&pyr.tiles).enumerate() {
            let mut rows: Vec<&mut [[f32; 3]]> = (out.iter_mut())
                .map(|img| &mut img.data[t * tile_pixels..])
                .collect();
            let (slots, stride) = (pyr.slots, pyr.stride);
            self.layout
                .convert_tile(&mut rows, cov, sums, slots, stride, spp, bessel);
        }
        out
    }
}

impl CovLayout {
    /// The layout of the pyramid `pyr` (of `strategies`); with `on`
    /// false, no lengths (no covariance).
    pub(super) fn new(pyr: &PyramidFilm, strategies: &[Strategy], on: bool) -> CovLayout {
        let mut layout = CovLayout::default();
        if on && !strategies.is_empty() {
            let lengths = strategies.iter().map(|s| s.n()).max().unwrap_or(1) - 1;
            layout.lengths = lengths;
            layout.of_slot = vec![(0, 0); pyr.slots];
            layout.slots_of_length = vec![Vec::new(); lengths];
            for (k, st) in strategies.iter().enumerate() {
                let slot = pyr.slot_of[k];
                if slot == NO_SLOT {
                    continue;
                }
                let kind = match st.j() {
                    0 => 1,
                    -1 => 2,
                    _ => 0,
                };
                layout.of_slot[slot as usize] = ((st.n() - 2) as u16, kind);
                layout.slots_of_length[st.n() - 2].push(slot as usize);
            }
        }
        layout
    }

    /// Lengths L (0: no covariance).
    pub(super) fn lengths(&self) -> usize {
        self.lengths
    }

    /// The sums' length for a tile of `pixels` pixels.
    pub(super) fn tile_len(&self, pixels: usize) -> usize {
        pixels * self.lengths * SUMS
    }

    /// The images, one per length, zero (empty without the covariance).
    pub(super) fn images(&self, w: u32, h: u32) -> Vec<Image> {
        (0..self.lengths).map(|_| Image::new(w, h)).collect()
    }

    /// Writes Ĉ_pass / N of one tile (module doc) into `out` (per length,
    /// the tile's pixels from index 0), from its sums `cov` and its
    /// pyramid sums `sums` (`slots`, `stride`) of `spp` = N passes;
    /// `bessel` is N − 1.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn convert_tile(
        &self,
        out: &mut [&mut [[f32; 3]]],
        cov: &[PyrSum],
        sums: &[PyrSum],
        slots: usize,
        stride: usize,
        spp: u32,
        bessel: f64,
    ) {
        let l_count = self.lengths;
        if l_count == 0 {
            return;
        }
        let n = spp as f64;
        for q in 0..cov.len() / (l_count * SUMS) {
            for (l, img) in out.iter_mut().enumerate() {
                let cross = cov[(q * l_count + l) * SUMS + 3];
                let mut px = [0.0f32; 3];
                for c in 0..3 {
                    let (mut m, mut sq) = (0.0, 0.0);
                    for &slot in &self.slots_of_length[l] {
                        let ms = sums[(q * slots + slot) * stride + 1][c] / n;
                        m += ms;
                        sq += ms * ms;
                    }
                    let pass = (cross[c] - n * (m * m - sq)) / bessel;
                    px[c] = (pass / n) as f32;
                }
                img[q] = px;
            }
        }
    }

    fn base(&self, pixel: usize, slot: u16) -> (usize, u8) {
        let (l, kind) = self.of_slot[slot as usize];
        ((pixel * self.lengths + l as usize) * SUMS, kind)
    }

    /// An eye-side contribution `y` of slot `slot` to the tile's own pixel
    /// `pixel`: into Σ_s y_s, and −y² into the cross products.
    #[inline]
    pub(super) fn add_eye(&self, cov: &mut [PyrSum], pixel: usize, slot: u16, y: Rgb) {
        let (b, kind) = self.base(pixel, slot);
        debug_assert_eq!(kind, 0, "an eye-side strategy");
        let y = y.to_array();
        for c in 0..3 {
            let v = y[c] as f64;
            cov[b][c] += v;
            cov[b + 3][c] -= v * v;
        }
    }

    /// A splat `y` of slot `slot` to pixel `pixel` of the tile: into
    /// Σ_s y_s and into its strategy's sum of the pass.
    #[inline]
    pub(super) fn add_splat(&self, cov: &mut [PyrSum], pixel: usize, slot: u16, y: Rgb) {
        let (b, kind) = self.base(pixel, slot);
        let y = y.to_array();
        for c in 0..3 {
            let v = y[c] as f64;
            cov[b][c] += v;
            if kind > 0 {
                cov[b + kind as usize][c] += v;
            } else {
                // an eye-side strategy never splats; keep the estimate
                // honest if one did: its y² is then that of its sum
                debug_assert!(false, "an eye-side strategy splatted");
            }
        }
    }

    /// The end of a pass of a tile's sums: (Σ_s y_s)² minus the splatted
    /// strategies' y² into the cross products, the pass's sums cleared.
    pub(super) fn end_pass(&self, cov: &mut [PyrSum]) {
        for s in cov.chunks_exact_mut(SUMS) {
            for c in 0..3 {
                let (y, a, b) = (s[0][c], s[1][c], s[2][c]);
                s[3][c] += y * y - a * a - b * b;
                s[0][c] = 0.0;
                s[1][c] = 0.0;
                s[2][c] = 0.0;
            }
        }
    }
}
