//! The pass-major loop: every pass renders every tile (in parallel), then
//! every tile gathers what the pass sent it (`merge_into`, in parallel).
//! Its sums are full-frame: the film, and with the pyramid every
//! strategy's f64 sums, the covariance, the class and per-length films
//! (`memory` estimates them). The only loop for estimators without the
//! pyramid, and for the pyramid while its sums fit the budget.

use rayon::prelude::*;

use super::classes::{pick_classes, pick_lengths, ClassFilm};
use super::covariance::{CovLayout, CovarianceFilm};
use super::pyramid::{add_term, add_value, PyrSum, PyramidFilm};
use super::tile::{PyrSplat, RenderContext, TileWork};
use super::{add, to_image, written_zeros, Job, Rendered};
use crate::math::Rgb;
use crate::transport::bdpt::Part;
use crate::transport::pilot::{Moments, PilotTables};

/// Adds one pass to destination tile `d` (its film rows `film`, its
/// pyramid sums `pyramid`): the sources in tile order, each with its own
/// pixels (if it is `d`) before its splats, which is the order of a serial
/// merge of whole tiles, so the sums do not depend on the thread count.
/// Not inlined, so that profiles name it.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn merge_into(
    d: usize,
    film: &mut [[f64; 3]],
    pyramid: &mut [PyrSum],
    cov: &mut [PyrSum],
    cov_film: &CovLayout,
    works: &[TileWork],
    slots: usize,
    stride: usize,
) {
    for (t, work) in works.iter().enumerate() {
        let acc = &work.acc;
        if t == d {
            for (f, v) in film.iter_mut().zip(&acc.own) {
                for c in 0..3 {
                    f[c] += v[c];
                }
            }
        }
        for &(q, v) in &acc.splats[d] {
            add(&mut film[q as usize], v);
        }
        for s in &acc.pyramid_splats[d] {
            let idx = s.at as usize * stride;
            let weighted = s.value * s.weight;
            add_value(&mut pyramid[idx], s.value.to_array());
            add_value(&mut pyramid[idx + 1], weighted.to_array());
            let (pixel, slot) = s.pixel_slot(slots);
            if weighted != Rgb::ZERO {
                add(&mut film[pixel], weighted);
            }
            if !cov.is_empty() {
                cov_film.add_splat(cov, pixel, slot, weighted);
            }
        }
        for s in &acc.oracle_splats[d] {
            let idx = (s.pixel as usize * slots + s.slot as usize) * stride + 2;
            add_term(&mut pyramid[idx], s.m2);
        }
    }
    cov_film.end_pass(cov);
}

/// The pass-major render of `job`. `tables`: the pilot (None for the
/// estimators without one), which `optimal:progressive` (`moments` Some)
/// replaces before passes 1, 2, 4, …; returns the seconds those re-solves
/// took.
pub(super) fn render(
    job: &Job,
    tables: &mut Option<PilotTables>,
    mut moments: Option<&mut Moments>,
) -> (Rendered, f64) {
    let (scene, estimator, settings) = (job.scene, job.estimator, job.settings);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let npix = (w * h) as usize;
    let mut plan = job.plan(tables.as_ref());
    let strategies = &job.strategies;
    let mut film = written_zeros(npix, [0.0f64; 3]);
    let (mut nonfinite, mut rays) = (0u64, 0u64);
    let mut snapshots = Vec::new();
    let ntiles = h.div_ceil(super::TILE_ROWS) as usize;
    let tile_pixels = (super::TILE_ROWS * w) as usize;
    let mut pyr = PyramidFilm::new(&plan, strategies, w, h, plan.oracle);
    let (slots, stride) = (pyr.slots, pyr.stride);
    PyrSplat::check_index(tile_pixels, pyr.slots);
    let mut class_film = ClassFilm::new(npix, plan.classes.map_or(0, |c| c.count()));
    let mut length_film = ClassFilm::new(npix, job.lengths());
    let mut cov_film = CovarianceFilm::new(&pyr, strategies, w, h, job.covariance());
    let cov_layout = cov_film.layout.clone();
    let slot_of = pyr.slot_of.clone();
    let mut works: Vec<TileWork> = (0..ntiles).map(|_| TileWork::default()).collect();

    let mut pilot_seconds = 0.0;
    for pass in 0..settings.spp {
        // optimal:progressive: α from the pilot and passes 0..pass, solved
        // again before passes 1, 2, 4, 8, … (`pilot` module doc)
        if let (Some(m), true) = (moments.as_deref_mut(), pass.is_power_of_two()) {
            let t0 = std::time::Instant::now();
            m.add_passes(scene, estimator, settings.seed, pass / 2..pass);
            let mut t = m.solve(estimator.rule().expect("a combination"));
            t.spp = settings.pilot_spp;
            pilot_seconds += t0.elapsed().as_secs_f64();
            *tables = Some(t);
            plan = job.plan(tables.as_ref());
        }
        let ctx = RenderContext {
            plan: &plan,
            seed: settings.seed,
            w,
            h,
            ntiles,
            slot_of: &slot_of,
            slots,
            stride,
            classes: class_film.classes,
            lengths: length_film.classes,
            pyramid_on: settings.pyramid,
            cov_film: &cov_layout,
        };
        // One tile per job: rayon otherwise splits a range only down to
        // about (range / 2·threads) unless a job is stolen, and with the
        // cost of rows varying over the image the last thread kept
        // finishing a chunk of 32 tiles alone (6% of a pass idle on 2
        // threads).
        works
            .par_iter_mut()
            .zip(pyr.tiles.par_iter_mut())
            .zip(cov_film.tiles.par_iter_mut())
            .enumerate()
            .with_max_len(1)
            .for_each(|(t, ((work, pyramid), cov))| {
                ctx.render_tile(pass, t, work, pyramid, cov, Part::All)
            });
        let layout = ctx.cov_film;
        film.par_chunks_mut(tile_pixels)
            .zip(pyr.tiles.par_iter_mut())
            .zip(cov_film.tiles.par_iter_mut())
            .enumerate()
            .with_max_len(1)
            .for_each(|(d, ((film, pyramid), cov))| {
                merge_into(d, film, pyramid, cov, layout, &works, slots, stride)
            });
        class_film.merge(&works, tile_pixels, pick_classes);
        length_film.merge(&works, tile_pixels, pick_lengths);
        for work in &works {
            nonfinite += work.acc.nonfinite;
            rays += work.acc.rays;
        }
        if settings.snapshots.contains(&(pass + 1)) {
            let k = pass + 1;
            snapshots.push((
                k,
                to_image(w, h, &film, 1.0 / k as f64),
                job.start.elapsed().as_secs_f64(),
            ));
        }
        (job.progress)(pass + 1);
    }
    drop(works);

    let scale = 1.0 / settings.spp.max(1) as f64;
    let covariance = cov_film.images(&pyr, w, h, settings.spp, job.bessel());
    let (pyramid, oracle) = pyr.into_images(strategies, w, h, scale);
    let out = Rendered {
        image: to_image(w, h, &film, scale),
        pyramid,
        oracle,
        nonfinite,
        rays,
        snapshots,
        classes: class_film.images(w, h, scale),
        lengths: length_film.images(w, h, scale),
        covariance,
    };
    (out, pilot_seconds)
}
