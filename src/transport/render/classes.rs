//! The film of the path classes (`RenderSettings::classes`): one f64 RGB
//! sum per pixel and class, pixel-major (`[pixel · K + class]`, K classes
//! with "other"), fed by the same weighted f32 values as the film.
//!
//! Every contribution that reaches the film reaches exactly one class sum
//! with the very same value, and in the same order (a tile's own pixels,
//! then the splats by source tile), so Σ_class = film holds for every
//! pixel up to the rounding of the f64 additions, which are grouped
//! differently (README "Path classes": exact to the last rounding, not bit
//! for bit).
//!
//! The same film, with the path length n (index n − 2) as the class, gives
//! the per-length images of every estimator (`RenderSettings::lengths`,
//! the report's distance to the optimum per length, docs/estimators.md).

use rayon::prelude::*;

use super::{add, to_image, TileAcc, TileWork};
use crate::image::Image;
use crate::math::Rgb;

/// A class contribution splatted to another pixel: pixel within the
/// destination tile, class, weighted value.
#[derive(Clone, Copy)]
pub(super) struct ClassSplat {
    pub(super) pixel: u32,
    pub(super) class: u16,
    pub(super) value: Rgb,
}

impl TileAcc {
    /// Adds the weighted contribution `weighted` of class `class`, as the
    /// film got it: to the tile's own pixel `own_index`, or splatted to
    /// pixel `pixel` of tile `tile`.
    pub(super) fn add_class(
        &mut self,
        classes: usize,
        class: usize,
        own_index: usize,
        dest: Option<(usize, u32)>,
        weighted: Rgb,
    ) {
        split_add(
            &mut self.class_own,
            &mut self.class_splats,
            classes,
            class,
            own_index,
            dest,
            weighted,
        );
    }

    /// `add_class` for the per-length film: class n − 2 of `lengths`.
    pub(super) fn add_length(
        &mut self,
        lengths: usize,
        n: usize,
        own_index: usize,
        dest: Option<(usize, u32)>,
        weighted: Rgb,
    ) {
        split_add(
            &mut self.length_own,
            &mut self.length_splats,
            lengths,
            n - 2,
            own_index,
            dest,
            weighted,
        );
    }

    /// Empties the class buffers for a pass (`TileAcc::clear`).
    pub(super) fn clear_classes(&mut self, pixels: usize, tiles: usize, classes: usize) {
        split_clear(
            &mut self.class_own,
            &mut self.class_splats,
            pixels * classes,
            tiles,
        );
    }

    /// Empties the per-length buffers for a pass.
    pub(super) fn clear_lengths(&mut self, pixels: usize, tiles: usize, lengths: usize) {
        split_clear(
            &mut self.length_own,
            &mut self.length_splats,
            pixels * lengths,
            tiles,
        );
    }
}

fn split_add(
    own: &mut [[f64; 3]],
    splats: &mut [Vec<ClassSplat>],
    classes: usize,
    class: usize,
    own_index: usize,
    dest: Option<(usize, u32)>,
    weighted: Rgb,
) {
    match dest {
        Some((t, pixel)) => splats[t].push(ClassSplat {
            pixel,
            class: class as u16,
            value: weighted,
        }),
        None => add(&mut own[own_index * classes + class], weighted),
    }
}

fn split_clear(
    own: &mut Vec<[f64; 3]>,
    splats: &mut Vec<Vec<ClassSplat>>,
    len: usize,
    tiles: usize,
) {
    own.clear();
    own.resize(len, [0.0; 3]);
    splats.resize_with(tiles, Vec::new);
    splats.iter_mut().for_each(Vec::clear);
}

/// Which buffers of a tile a film gathers: (own sums, splats by tile).
pub(super) type Pick = fn(&TileAcc) -> (&[[f64; 3]], &[Vec<ClassSplat>]);

/// The path classes' buffers.
pub(super) fn pick_classes(a: &TileAcc) -> (&[[f64; 3]], &[Vec<ClassSplat>]) {
    (&a.class_own, &a.class_splats)
}

/// The per-length buffers.
pub(super) fn pick_lengths(a: &TileAcc) -> (&[[f64; 3]], &[Vec<ClassSplat>]) {
    (&a.length_own, &a.length_splats)
}

/// Adds one pass to the class sums of destination tile `d` in the order
/// of `merge_into`: the sources in tile order, each with its own pixels
/// (if it is `d`) before its splats.
fn merge_tile(d: usize, sums: &mut [[f64; 3]], works: &[TileWork], classes: usize, pick: Pick) {
    for (t, work) in works.iter().enumerate() {
        let (own, splats) = pick(&work.acc);
        if t == d {
            for (f, v) in sums.iter_mut().zip(own) {
                for c in 0..3 {
                    f[c] += v[c];
                }
            }
        }
        for s in &splats[d] {
            add(
                &mut sums[s.pixel as usize * classes + s.class as usize],
                s.value,
            );
        }
    }
}

/// The class sums of every pixel and class.
pub(super) struct ClassFilm {
    pub(super) classes: usize,
    sums: Vec<[f64; 3]>,
}

impl ClassFilm {
    /// K classes (0 without path classes) of `pixels` pixels.
    pub(super) fn new(pixels: usize, classes: usize) -> ClassFilm {
        ClassFilm {
            classes,
            sums: super::written_zeros(pixels * classes, [0.0f64; 3]),
        }
    }

    /// Gathers one pass of `works` (tiles of `tile_pixels` pixels).
    pub(super) fn merge(&mut self, works: &[TileWork], tile_pixels: usize, pick: Pick) {
        let k = self.classes;
        if k == 0 {
            return;
        }
        self.sums
            .par_chunks_mut(tile_pixels * k)
            .enumerate()
            .with_max_len(1)
            .for_each(|(d, sums)| merge_tile(d, sums, works, k, pick));
    }

    /// One image per class, the sums times `scale`.
    pub(super) fn images(&self, w: u32, h: u32, scale: f64) -> Vec<Image> {
        (0..self.classes)
            .map(|c| {
                let one: Vec<[f64; 3]> = self
                    .sums
                    .iter()
                    .skip(c)
                    .step_by(self.classes)
                    .copied()
                    .collect();
                to_image(w, h, &one, scale)
            })
            .collect()
    }
}
