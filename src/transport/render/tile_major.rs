//! The pyramid render, tile-major: the sums of every strategy C[i,j] exist
//! only for the tiles in flight, so that the peak memory is about that of
//! the f32 images (docs/performance.md#pyramid-memory).
//!
//! A pixel's eye-side strategies (j ≥ 1 and C[−1,j]) receive additions
//! only from its own samples, one pass after the other; its splatted ones
//! (C[i,0], C[i,−1]) and its film receive, in pass p, the splats of every
//! tile in tile order, the film its own eye-side sum of the pass in its own
//! tile's turn (`merge_into`). So the render has two phases:
//!
//! 1. pass-major, `Part::Splats` of every sample (the light walk, y_0 and
//!    the splatted strategies): the splats are kept, by destination tile
//!    and pass, in source-tile order;
//! 2. tile-major, every tile in parallel: for p = 0..spp, `Part::Rest` of
//!    its samples (the light walk again, from the same random numbers),
//!    then pass p's splats to it, with the film's own sum in its turn.
//!
//! Every accumulator thus receives the same additions in the same order as
//! in `pass_major`: the images are bit-identical to it at any thread count.
//! The cost is the second light walk per sample.

use std::sync::Mutex;

use rayon::prelude::*;

use super::pyramid::{convert_tile, PyramidFilm, TileRows};
use super::{
    add, add_term, add_value, scaled, written_zeros, OracleSplat, PyrSplat, RenderContext,
    RenderSettings, Rendered, TileWork, TILE_ROWS,
};
use crate::image::Image;
use crate::math::Rgb;
use crate::transport::bdpt::Part;
use crate::transport::strategy::Strategy;

/// The splats of every pass to one tile, pass after pass, each pass in
/// source-tile order. One buffer per tile (not per pass), so that it is
/// large enough to be its own mapping, returned to the system when the
/// tile is done (small buffers would stay in the heap, and in the peak).
#[derive(Default)]
struct Inbox {
    splats: Vec<PyrSplat>,
    oracle: Vec<OracleSplat>,
    passes: Vec<PassEnd>,
}

/// Where the splats of a pass end in `Inbox`, and how many of them come
/// from the sources before the tile itself (the film adds the tile's own
/// eye-side sum of the pass after those).
#[derive(Clone, Copy)]
struct PassEnd {
    splats: usize,
    own_at: usize,
    oracle: usize,
}

/// The pyramid render (`settings.pyramid`, no path classes).
pub(super) fn render(
    ctx: &RenderContext,
    strategies: &[Strategy],
    settings: &RenderSettings,
    start: std::time::Instant,
    progress: &(dyn Fn(u32) + Sync),
) -> Rendered {
    let (w, h, ntiles, spp) = (ctx.w, ctx.h, ctx.ntiles, settings.spp);
    let tile_pixels = (TILE_ROWS * w) as usize;
    let layout = PyramidFilm::layout(ctx.plan, strategies, ctx.plan.oracle);
    let (mut nonfinite, mut rays) = (0u64, 0u64);

    // Phase 1: the splats of every pass, by destination tile.
    let mut inbox: Vec<Inbox> = (0..ntiles).map(|_| Inbox::default()).collect();
    let mut works: Vec<TileWork> = (0..ntiles).map(|_| TileWork::default()).collect();
    for pass in 0..spp {
        works
            .par_iter_mut()
            .enumerate()
            .with_max_len(1)
            .for_each(|(t, work)| ctx.render_tile(pass, t, work, &mut [], Part::Splats));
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
    drop(works);
    release_freed_heap();

    // Phase 2: every tile, all its passes.
    let (mut imgs, mut m2) = layout.images(strategies, w, h);
    let used = layout.used();
    let rows = layout.tile_rows(&mut imgs, &mut m2, tile_pixels, ntiles);
    let mut image = Image::new(w, h);
    let levels: Vec<u32> = (1..=spp)
        .filter(|k| settings.snapshots.contains(k))
        .collect();
    let mut snaps: Vec<Image> = levels.iter().map(|_| Image::new(w, h)).collect();
    let mut snap_rows: Vec<Vec<&mut [[f32; 3]]>> = (0..ntiles).map(|_| Vec::new()).collect();
    for snap in snaps.iter_mut() {
        for (row, chunk) in snap_rows.iter_mut().zip(snap.data.chunks_mut(tile_pixels)) {
            row.push(chunk);
        }
    }
    // Per snapshot, when its last tile got there; passes reported so far.
    let snap_times = Mutex::new(vec![0.0f64; levels.len()]);
    let reported = Mutex::new((0usize, 0u32));
    let tile = TileJob {
        ctx,
        layout: &layout,
        used: &used,
        spp,
        levels: &levels,
        start,
        snap_times: &snap_times,
    };
    let counts: Vec<(u64, u64)> = (inbox.into_par_iter())
        .zip(rows)
        .zip(image.data.par_chunks_mut(tile_pixels))
        .zip(snap_rows)
        .enumerate()
        .with_max_len(1)
        .map(|(t, (((inbox, mut out), img), mut snaps))| {
            let counts = tile.run(t, inbox, &mut out, img, &mut snaps);
            let mut r = reported.lock().unwrap();
            r.0 += 1;
            let k = (r.0 * spp as usize / ntiles) as u32;
            if k > r.1 {
                r.1 = k;
                progress(k);
            }
            counts
        })
        .collect();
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
        classes: Vec::new(),
    }
}

impl Inbox {
    /// Appends the splats one pass of `works` sent to tile `d`, in source
    /// order.
    fn gather(&mut self, d: usize, works: &[TileWork]) {
        let mut own_at = 0;
        for (t, work) in works.iter().enumerate() {
            if t == d {
                own_at = self.splats.len();
            }
            self.splats.extend_from_slice(&work.acc.pyramid_splats[d]);
            self.oracle.extend_from_slice(&work.acc.oracle_splats[d]);
        }
        self.passes.push(PassEnd {
            splats: self.splats.len(),
            own_at,
            oracle: self.oracle.len(),
        });
    }
}

/// What phase 2 of every tile shares.
struct TileJob<'a> {
    ctx: &'a RenderContext<'a>,
    layout: &'a PyramidFilm,
    used: &'a [usize],
    spp: u32,
    levels: &'a [u32],
    start: std::time::Instant,
    snap_times: &'a Mutex<Vec<f64>>,
}

impl TileJob<'_> {
    /// All passes of tile `t`, its splats `inbox` (by pass); writes its
    /// rows of the pyramid images `out`, of the image `img` and of the
    /// snapshots. Returns (NaN/Inf dropped, rays).
    fn run(
        &self,
        t: usize,
        inbox: Inbox,
        out: &mut TileRows,
        img: &mut [[f32; 3]],
        snaps: &mut [&mut [[f32; 3]]],
    ) -> (u64, u64) {
        let ctx = self.ctx;
        let (slots, stride) = (self.layout.slots, self.layout.stride);
        let pixels = img.len();
        let mut sums = written_zeros(self.layout.tile_len(pixels), [0.0f64; 3]);
        let mut film = vec![[0.0f64; 3]; pixels];
        let mut work = TileWork::default();
        let (mut nonfinite, mut rays) = (0u64, 0u64);
        let mut from = PassEnd {
            splats: 0,
            own_at: 0,
            oracle: 0,
        };
        for (pass, &to) in (0..self.spp).zip(&inbox.passes) {
            ctx.render_tile(pass, t, &mut work, &mut sums, Part::Rest);
            nonfinite += work.acc.nonfinite;
            rays += work.acc.rays;
            let splats = &inbox.splats[from.splats..to.splats];
            let oracle = &inbox.oracle[from.oracle..to.oracle];
            let own_at = to.own_at - from.splats;
            merge_pass(
                &mut film,
                &mut sums,
                &work.acc.own,
                splats,
                own_at,
                oracle,
                slots,
                stride,
            );
            from = to;
            if let Some(l) = self.levels.iter().position(|&k| k == pass + 1) {
                let scale = 1.0 / (pass + 1) as f64;
                for (o, s) in snaps[l].iter_mut().zip(&film) {
                    *o = scaled(*s, scale);
                }
                let now = self.start.elapsed().as_secs_f64();
                let mut times = self.snap_times.lock().unwrap();
                times[l] = times[l].max(now);
            }
        }
        let scale = 1.0 / self.spp.max(1) as f64;
        for (o, s) in img.iter_mut().zip(&film) {
            *o = scaled(*s, scale);
        }
        drop(inbox);
        convert_tile(out, &sums, self.used, slots.max(1), stride, scale);
        (nonfinite, rays)
    }
}

/// Adds one pass's splats and own eye-side sums to a tile, in the order of
/// `merge_into`: the film gets the splats of the sources before the tile,
/// then its own sums, then the other splats; the pyramid sums the splats
/// in source order. Not inlined, so that profiles name it.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn merge_pass(
    film: &mut [[f64; 3]],
    pyramid: &mut [[f64; 3]],
    own: &[[f64; 3]],
    splats: &[PyrSplat],
    own_at: usize,
    oracle: &[OracleSplat],
    slots: usize,
    stride: usize,
) {
    for (k, s) in splats.iter().enumerate() {
        if k == own_at {
            add_own(film, own);
        }
        let idx = (s.pixel as usize * slots + s.slot as usize) * stride;
        let weighted = s.value * s.weight;
        add_value(&mut pyramid[idx], s.value.to_array());
        add_value(&mut pyramid[idx + 1], weighted.to_array());
        if weighted != Rgb::ZERO {
            add(&mut film[s.pixel as usize], weighted);
        }
    }
    if own_at == splats.len() {
        add_own(film, own);
    }
    for s in oracle {
        let idx = (s.pixel as usize * slots + s.slot as usize) * stride + 2;
        add_term(&mut pyramid[idx], s.m2);
    }
}

fn add_own(film: &mut [[f64; 3]], own: &[[f64; 3]]) {
    for (f, v) in film.iter_mut().zip(own) {
        for c in 0..3 {
            f[c] += v[c];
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
