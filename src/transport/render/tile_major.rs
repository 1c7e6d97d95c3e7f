//! The pyramid render, tile-major: the f64 sums of every strategy C[i,j]
//! (and the covariance, class and per-length sums) exist only for the
//! tiles in flight, so that the peak memory is about that of the f32
//! images or of the kept splats, whichever is larger (`memory`, README
//! "Memory of the pyramid").
//!
//! A pixel's eye-side strategies (j ≥ 1 and C[−1,j]) receive additions
//! only from its own samples, one pass after the other; its splatted ones
//! (C[i,0], C[i,−1]) and its film receive, in pass p, the splats of every
//! tile in tile order, the film its own eye-side sum of the pass in its own
//! tile's turn (`pass_major::merge_into`). So the render has two phases:
//!
//! 1. pass-major, `Part::Splats` of every sample (the light walk, y_0 and
//!    the splatted strategies): the splats (pyramid, oracle, class) are
//!    kept, by destination tile and pass, in source-tile order;
//! 2. tile-major, every tile in parallel: for p = 0..spp, `Part::Rest` of
//!    its samples (the light walk again, from the same random numbers,
//!    its rays tested only against the primitive phase 1 recorded as their
//!    closest hit: `transport::tape`), then pass p's splats to it, with the
//!    own sums in their turn, then the covariance's end of pass.
//!
//! Every accumulator thus receives the same additions in the same order as
//! in `pass_major`: the images are bit-identical to it at any thread count.
//! The per-length film's splats are the pyramid splats of nonzero weighted
//! value (their length is their slot's), so they are not kept twice. The
//! cost is the second light walk per sample (without its BVH traversals)
//! and 4 bytes per light-walk ray until the tile is done.

use std::sync::Mutex;

use rayon::prelude::*;

use super::covariance::CovLayout;
use super::pyramid::{add_term, add_value, convert_tile, PyrSum, PyramidFilm, TileRows, NO_SLOT};
use super::tile::{OracleSplat, PyrSplat, RenderContext, TileAcc, TileWork};
use super::{add, scaled, written_zeros, ClassSplat, Job, Rendered, TILE_ROWS};
use crate::image::Image;
use crate::math::Rgb;
use crate::transport::bdpt::Part;
use crate::transport::tape::HitTape;

/// The splats of every pass to one tile, pass after pass, each pass in
/// source-tile order. One buffer per tile (not per pass), so that it is
/// large enough to be its own mapping, returned to the system when the
/// tile is done (small buffers would stay in the heap, and in the peak).
#[derive(Default)]
struct Inbox {
    splats: Vec<PyrSplat>,
    oracle: Vec<OracleSplat>,
    classes: Vec<ClassSplat>,
    passes: Vec<PassEnd>,
}

/// Where the splats of a pass end in `Inbox`, and how many of them come
/// from the sources before the tile itself (its own sums of the pass are
/// added after those).
#[derive(Clone, Copy, Default)]
struct PassEnd {
    splats: usize,
    own_at: usize,
    oracle: usize,
    classes: usize,
    class_own_at: usize,
}

impl Inbox {
    /// Appends the splats one pass of `works` sent to tile `d`, in source
    /// order.
    fn gather(&mut self, d: usize, works: &[TileWork]) {
        let (mut own_at, mut class_own_at) = (0, 0);
        for (t, work) in works.iter().enumerate() {
            if t == d {
                own_at = self.splats.len();
                class_own_at = self.classes.len();
            }
            let acc = &work.acc;
            debug_assert!(
                acc.splats[d].is_empty(),
                "the pyramid carries the film's splats"
            );
            self.splats.extend_from_slice(&acc.pyramid_splats[d]);
            self.oracle.extend_from_slice(&acc.oracle_splats[d]);
            if let Some(c) = acc.class_splats.get(d) {
                self.classes.extend_from_slice(c);
            }
        }
        self.passes.push(PassEnd {
            splats: self.splats.len(),
            own_at,
            oracle: self.oracle.len(),
            classes: self.classes.len(),
            class_own_at,
        });
    }
}

/// Splats per pass of the pass-0 light walks of every `step`-th tile
/// (`Part::Splats`), scaled to the whole image: (pyramid, oracle, class)
/// splats and the hit tape's entries (light-walk rays). `memory`
/// estimates the kept splats and tapes from it.
pub(super) fn splats_per_pass(job: &Job, step: usize) -> [f64; 4] {
    let plan = job.plan(None);
    let layout = PyramidFilm::layout(&plan, &job.strategies, plan.oracle);
    let cov = CovLayout::default();
    let ctx = context(job, &plan, &layout, &cov, false);
    let sampled: Vec<usize> = (0..ctx.ntiles).step_by(step.max(1)).collect();
    let counts: Vec<[usize; 4]> = (sampled.par_iter())
        .with_max_len(1)
        .map_init(TileWork::default, |work, &t| {
            work.scratch.tape().record();
            ctx.render_tile(0, t, work, &mut [], &mut [], Part::Splats);
            let tape = work.scratch.tape().take().len();
            let a = &work.acc;
            fn n<T>(v: &[Vec<T>]) -> usize {
                v.iter().map(Vec::len).sum()
            }
            [
                n(&a.pyramid_splats),
                n(&a.oracle_splats),
                n(&a.class_splats),
                tape,
            ]
        })
        .collect();
    let scale = ctx.ntiles as f64 / sampled.len().max(1) as f64;
    let mut out = [0.0; 4];
    for c in counts {
        for k in 0..4 {
            out[k] += c[k] as f64 * scale;
        }
    }
    out
}

/// The context of every tile; `eye`: with the eye-side films (phase 2),
/// else only what phase 1 keeps (no per-length film, no covariance).
fn context<'a>(
    job: &Job,
    plan: &'a crate::transport::bdpt::Plan<'a>,
    layout: &'a PyramidFilm,
    cov: &'a CovLayout,
    eye: bool,
) -> RenderContext<'a> {
    let (w, h) = (job.scene.camera.width, job.scene.camera.height);
    RenderContext {
        plan,
        seed: job.settings.seed,
        w,
        h,
        ntiles: h.div_ceil(TILE_ROWS) as usize,
        slot_of: &layout.slot_of,
        slots: layout.slots,
        stride: layout.stride,
        classes: job.classes(),
        lengths: if eye { job.lengths() } else { 0 },
        pyramid_on: true,
        cov_film: cov,
    }
}

/// The tile-major render of `job` (with the pyramid; no pilot).
pub(super) fn render(job: &Job) -> Rendered {
    let settings = job.settings;
    let plan = job.plan(None);
    let strategies = &job.strategies;
    let layout = PyramidFilm::layout(&plan, strategies, plan.oracle);
    let cov_layout = CovLayout::new(&layout, strategies, job.covariance());
    let no_cov = CovLayout::default();
    let (w, h, spp) = (
        job.scene.camera.width,
        job.scene.camera.height,
        settings.spp,
    );
    let phase1 = context(job, &plan, &layout, &no_cov, false);
    let ntiles = phase1.ntiles;
    let tile_pixels = phase1.tile_pixels();
    PyrSplat::check_index(tile_pixels, layout.slots);
    let (mut nonfinite, mut rays) = (0u64, 0u64);

    // Phase 1: the splats of every pass, by destination tile, and each
    // tile's light-walk hits (`HitTape`), which phase 2 replays.
    let mut inbox: Vec<Inbox> = (0..ntiles).map(|_| Inbox::default()).collect();
    let mut works: Vec<TileWork> = (0..ntiles).map(|_| TileWork::default()).collect();
    for work in &mut works {
        work.scratch.tape().record();
    }
    for pass in 0..spp {
        works
            .par_iter_mut()
            .enumerate()
            .with_max_len(1)
            .for_each(|(t, work)| {
                phase1.render_tile(pass, t, work, &mut [], &mut [], Part::Splats)
            });
        inbox
            .par_iter_mut()
            .enumerate()
            .with_max_len(1)
            .for_each(|(d, inbox)| inbox.gather(d, &works));
        for work in &works {
            nonfinite += work.acc.nonfinite;
            rays += work.acc.rays;
        }
    }
    let tapes: Vec<Vec<u32>> = (works.iter_mut())
        .map(|w| w.scratch.tape().take())
        .collect();
    drop(works);
    release_freed_heap();

    // Phase 2: every tile, all its passes, into its rows of the outputs.
    let (mut imgs, mut m2) = layout.images(strategies, w, h);
    let used = layout.used();
    let mut n_of_slot = vec![0u8; layout.slots];
    for (st, &slot) in strategies.iter().zip(&layout.slot_of) {
        if slot != NO_SLOT {
            n_of_slot[slot as usize] = st.n() as u8;
        }
    }
    let mut rows = layout.tile_rows(&mut imgs, &mut m2, tile_pixels, ntiles);
    let mut image = Image::new(w, h);
    let levels: Vec<u32> = (1..=spp)
        .filter(|k| settings.snapshots.contains(k))
        .collect();
    let mut snaps: Vec<Image> = levels.iter().map(|_| Image::new(w, h)).collect();
    let mut classes: Vec<Image> = (0..job.classes()).map(|_| Image::new(w, h)).collect();
    let mut lengths: Vec<Image> = (0..job.lengths()).map(|_| Image::new(w, h)).collect();
    let mut covariance = cov_layout.images(w, h);
    // Per tile, its rows of every image of each kind (appended in that
    // order to the pyramid's rows of the tile: `Outputs::split`).
    let mut extra: Vec<Vec<&mut [[f32; 3]]>> = (0..ntiles).map(|_| Vec::new()).collect();
    for img in (snaps.iter_mut())
        .chain(classes.iter_mut())
        .chain(lengths.iter_mut())
        .chain(covariance.iter_mut())
    {
        for (row, chunk) in extra.iter_mut().zip(img.data.chunks_mut(tile_pixels)) {
            row.push(chunk);
        }
    }
    // Per snapshot, when its last tile got there; tiles done, passes
    // reported so far.
    let snap_times = Mutex::new(vec![0.0f64; levels.len()]);
    let reported = Mutex::new((0usize, 0u32));
    let phase2 = context(job, &plan, &layout, &cov_layout, true);
    let tile = TileJob {
        ctx: &phase2,
        layout: &layout,
        used: &used,
        n_of_slot: &n_of_slot,
        spp,
        levels: &levels,
        bessel: job.bessel(),
        start: job.start,
        snap_times: &snap_times,
    };
    let counts: Vec<(u64, u64)> = (inbox.into_par_iter())
        .zip(tapes)
        .map(|(inbox, tape)| (inbox, HitTape::replay(tape)))
        .zip(rows.par_iter_mut())
        .zip(image.data.par_chunks_mut(tile_pixels))
        .zip(extra)
        .enumerate()
        .with_max_len(1)
        .map(|(t, ((((inbox, tape), out), img), mut extra))| {
            let counts = tile.run(t, inbox, tape, out, img, &mut extra);
            let mut r = reported.lock().unwrap();
            r.0 += 1;
            let k = (r.0 * spp as usize / ntiles) as u32;
            if k > r.1 {
                r.1 = k;
                (job.progress)(k);
            }
            counts
        })
        .collect();
    drop(rows);
    for (n, r) in counts {
        nonfinite += n;
        rays += r;
    }
    let times = snap_times.into_inner().unwrap();
    let snapshots = (levels.iter().zip(snaps).zip(times))
        .map(|((&k, img), t)| (k, img, t))
        .collect();
    Rendered {
        image,
        pyramid: imgs,
        oracle: m2,
        nonfinite,
        rays,
        snapshots,
        classes,
        lengths,
        covariance,
    }
}

/// What phase 2 of every tile shares.
struct TileJob<'a> {
    ctx: &'a RenderContext<'a>,
    layout: &'a PyramidFilm,
    used: &'a [usize],
    /// The path length n of each slot's strategy.
    n_of_slot: &'a [u8],
    spp: u32,
    levels: &'a [u32],
    bessel: f64,
    start: std::time::Instant,
    snap_times: &'a Mutex<Vec<f64>>,
}

/// The f64 sums of one tile in flight.
struct TileSums {
    film: Vec<[f64; 3]>,
    pyramid: Vec<PyrSum>,
    cov: Vec<PyrSum>,
    classes: Vec<[f64; 3]>,
    lengths: Vec<[f64; 3]>,
}

impl TileJob<'_> {
    /// All passes of tile `t`, its splats `inbox` (by pass) and its
    /// light walks' hits `tape` (phase 1's, replayed); writes its
    /// rows of the pyramid images `out`, of the image `img` and `extra`
    /// (the snapshots', classes', lengths', covariance's rows). Returns
    /// (NaN/Inf dropped, rays).
    fn run(
        &self,
        t: usize,
        inbox: Inbox,
        tape: HitTape,
        out: &mut TileRows,
        img: &mut [[f32; 3]],
        extra: &mut [&mut [[f32; 3]]],
    ) -> (u64, u64) {
        let ctx = self.ctx;
        let (slots, stride) = (self.layout.slots, self.layout.stride);
        let pixels = img.len();
        let (k, l) = (ctx.classes, ctx.lengths);
        let mut sums = TileSums {
            film: vec![[0.0f64; 3]; pixels],
            pyramid: written_zeros(self.layout.tile_len(pixels), [0.0f64; 3]),
            cov: written_zeros(ctx.cov_film.tile_len(pixels), [0.0f64; 3]),
            classes: vec![[0.0f64; 3]; pixels * k],
            lengths: vec![[0.0f64; 3]; pixels * l],
        };
        let mut work = TileWork::default();
        *work.scratch.tape() = tape;
        let (mut nonfinite, mut rays) = (0u64, 0u64);
        let mut from = PassEnd::default();
        for (pass, &to) in (0..self.spp).zip(&inbox.passes) {
            ctx.render_tile(
                pass,
                t,
                &mut work,
                &mut sums.pyramid,
                &mut sums.cov,
                Part::Rest,
            );
            nonfinite += work.acc.nonfinite;
            rays += work.acc.rays;
            let pass_in = PassSplats {
                splats: &inbox.splats[from.splats..to.splats],
                own_at: to.own_at - from.splats,
                oracle: &inbox.oracle[from.oracle..to.oracle],
                classes: &inbox.classes[from.classes..to.classes],
                class_own_at: to.class_own_at - from.classes,
            };
            merge_pass(
                &mut sums,
                &work.acc,
                &pass_in,
                ctx,
                self.n_of_slot,
                slots,
                stride,
            );
            from = to;
            if let Some(s) = self.levels.iter().position(|&k| k == pass + 1) {
                let scale = 1.0 / (pass + 1) as f64;
                for (o, v) in extra[s].iter_mut().zip(&sums.film) {
                    *o = scaled(*v, scale);
                }
                let now = self.start.elapsed().as_secs_f64();
                let mut times = self.snap_times.lock().unwrap();
                times[s] = times[s].max(now);
            }
        }
        drop(inbox);
        assert!(
            work.scratch.tape().finished(),
            "tile {t}: the light walks did not replay their whole hit tape"
        );
        drop(work);
        let scale = 1.0 / self.spp.max(1) as f64;
        for (o, s) in img.iter_mut().zip(&sums.film) {
            *o = scaled(*s, scale);
        }
        let extra = &mut extra[self.levels.len()..];
        let (class_rows, extra) = extra.split_at_mut(k);
        let (length_rows, cov_rows) = extra.split_at_mut(l);
        write_split(class_rows, &sums.classes, scale);
        write_split(length_rows, &sums.lengths, scale);
        let (spp, bessel) = (self.spp, self.bessel);
        (ctx.cov_film).convert_tile(
            cov_rows,
            &sums.cov,
            &sums.pyramid,
            slots,
            stride,
            spp,
            bessel,
        );
        convert_tile(out, &sums.pyramid, self.used, slots.max(1), stride, scale);
        (nonfinite, rays)
    }
}

/// One pass's splats to a tile (slices of its `Inbox`).
struct PassSplats<'a> {
    splats: &'a [PyrSplat],
    own_at: usize,
    oracle: &'a [OracleSplat],
    classes: &'a [ClassSplat],
    class_own_at: usize,
}

/// Adds one pass's splats `p` and own eye-side sums `own` to a tile's
/// sums, in the order of `pass_major::merge_into` and `classes::
/// merge_tile`: a film gets the splats of the sources before the tile,
/// then its own sums, then the other splats; the pyramid and the
/// covariance the splats in source order, then the covariance its end of
/// pass. Not inlined, so that profiles name it.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn merge_pass(
    sums: &mut TileSums,
    own: &TileAcc,
    p: &PassSplats,
    ctx: &RenderContext,
    n_of_slot: &[u8],
    slots: usize,
    stride: usize,
) {
    let (l, cov_film) = (ctx.lengths, ctx.cov_film);
    let cov_on = !sums.cov.is_empty();
    for (k, s) in p.splats.iter().enumerate() {
        if k == p.own_at {
            add_own(&mut sums.film, &own.own);
            add_own(&mut sums.lengths, &own.length_own);
        }
        let idx = s.at as usize * stride;
        let weighted = s.value * s.weight;
        add_value(&mut sums.pyramid[idx], s.value.to_array());
        add_value(&mut sums.pyramid[idx + 1], weighted.to_array());
        let (pixel, slot) = s.pixel_slot(slots);
        if weighted != Rgb::ZERO {
            add(&mut sums.film[pixel], weighted);
            if l > 0 {
                let n = n_of_slot[slot as usize] as usize;
                add(&mut sums.lengths[pixel * l + n - 2], weighted);
            }
        }
        if cov_on {
            cov_film.add_splat(&mut sums.cov, pixel, slot, weighted);
        }
    }
    if p.own_at == p.splats.len() {
        add_own(&mut sums.film, &own.own);
        add_own(&mut sums.lengths, &own.length_own);
    }
    for s in p.oracle {
        let idx = (s.pixel as usize * slots + s.slot as usize) * stride + 2;
        add_term(&mut sums.pyramid[idx], s.m2);
    }
    let k = ctx.classes;
    for (i, s) in p.classes.iter().enumerate() {
        if i == p.class_own_at {
            add_own(&mut sums.classes, &own.class_own);
        }
        add(
            &mut sums.classes[s.pixel as usize * k + s.class as usize],
            s.value,
        );
    }
    if p.class_own_at == p.classes.len() {
        add_own(&mut sums.classes, &own.class_own);
    }
    cov_film.end_pass(&mut sums.cov);
}

fn add_own(film: &mut [[f64; 3]], own: &[[f64; 3]]) {
    for (f, v) in film.iter_mut().zip(own) {
        for c in 0..3 {
            f[c] += v[c];
        }
    }
}

/// Writes pixel-major sums of K images (`[pixel · K + k]`), times `scale`,
/// into their rows `rows` (one per image).
fn write_split(rows: &mut [&mut [[f32; 3]]], sums: &[[f64; 3]], scale: f64) {
    let k = rows.len();
    for (c, row) in rows.iter_mut().enumerate() {
        for (o, s) in row.iter_mut().zip(sums.iter().skip(c).step_by(k)) {
            *o = scaled(*s, scale);
        }
    }
}

/// Returns the heap's free pages to the system. Phase 1's buckets (one
/// small buffer per source and destination tile, one pass of splats: 20 MB
/// at 512², 11 vertices) are freed before phase 2 but glibc keeps them
/// resident, in the peak at the end of phase 2.
fn release_freed_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free memory of the allocator.
    unsafe {
        libc::malloc_trim(0);
    }
}
