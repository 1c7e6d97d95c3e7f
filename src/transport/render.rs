//! The render loop and the film.
//!
//! A pass traces, for every pixel, one eye subpath and one light subpath
//! (so W·H light subpaths per pass) and evaluates the strategies. Eye-side
//! strategies (j ≥ 1) add to their own pixel; light-side strategies
//! (j ≤ 0) splat to the pixel their direction projects to.
//!
//! Normalization of splats: light-side contributions carry the whole-image
//! importance W_e = 1/(A_pe·A_img·cos⁴θ) (`Camera::importance`). The
//! importance of pixel p is W^{(p)} = W·H·W_e, and a pass averages over its
//! W·H light subpaths, so the two factors W·H cancel: after `spp` passes
//! both the pixel sums and the splat sums are divided by `spp`, and every
//! strategy's image estimates the same pixel measurement I_p (tested by the
//! furnace tests of every C_{i,j}).
//!
//! Determinism: every random stream is `Sampler::new(&[seed, pass,
//! pixel])`, the image is cut into row tiles rendered in parallel, and
//! after the pass every tile gathers, in parallel with the others, the
//! sums and splats the pass sent it, visiting the source tiles in tile
//! order: every pixel receives its additions in the same order at any
//! thread count, so the result is bit-identical. The pyramid renders
//! tile-major (`tile_major`) with the same order per pixel, hence the
//! same bits.

use rayon::prelude::*;

use crate::image::Image;
use crate::lpe::PathClasses;
use crate::math::Rgb;
use crate::rng::Sampler;
use crate::scene::Scene;

#[cfg(feature = "negative-controls")]
use super::bdpt::Defect;
use super::bdpt::{sample_pixel_part, Part, Plan, Scratch, Sink};
use super::pilot::{self, PilotTables};
use super::strategy::Strategy;
use super::Estimator;

mod classes;
mod pyramid;
mod tile_major;
use classes::{ClassFilm, ClassSplat};
use pyramid::{add_term, add_value, scaled, written_zeros, PyrSum, PyramidFilm, NO_SLOT};

/// Rows per tile.
const TILE_ROWS: u32 = 4;

/// Default passes of the pilot of `optimal` and `variance-aware`.
pub const DEFAULT_PILOT_SPP: u32 = 4;

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub spp: u32,
    pub max_vertices: u32,
    pub seed: u64,
    /// Also accumulate every strategy `C[i,j]` separately.
    pub pyramid: bool,
    /// With `pyramid`: also accumulate, for every strategy, the
    /// balance-mixture estimate of the second moment E(X²) of one pass's
    /// pixel estimate X of that strategy alone (`bdpt::oracle_terms`), the
    /// variance oracle of `check`.
    pub oracle: bool,
    /// Pass counts after which the image so far is kept (for convergence
    /// curves: the image after k passes is an independent-run estimate
    /// with k spp). Counts above `spp` are ignored.
    pub snapshots: Vec<u32>,
    /// Passes of the pilot of `optimal` and `variance-aware` (`pilot`;
    /// default 4); ignored by the other estimators.
    pub pilot_spp: u32,
    /// A deliberate defect for negative-control tests (feature
    /// `negative-controls`); no spec or flag can set it.
    #[cfg(feature = "negative-controls")]
    pub defect: Defect,
    /// Also accumulate the image of every path class (`lpe`); None: no split.
    pub classes: Option<std::sync::Arc<PathClasses>>,
}

impl RenderSettings {
    pub fn new(spp: u32, max_vertices: u32, seed: u64) -> RenderSettings {
        RenderSettings {
            spp,
            max_vertices,
            seed,
            pyramid: false,
            oracle: false,
            snapshots: Vec::new(),
            pilot_spp: DEFAULT_PILOT_SPP,
            #[cfg(feature = "negative-controls")]
            defect: Defect::None,
            classes: None,
        }
    }
}

pub struct RenderOutput {
    pub image: Image,
    /// (strategy name like `"C[0,1]"`, unweighted image, weighted image).
    pub pyramid: Vec<(String, Image, Image)>,
    /// With `RenderSettings::oracle`: per pyramid strategy (same order),
    /// the mean over passes of the second-moment estimate E(X²); else empty.
    pub oracle: Vec<Image>,
    /// Contributions that were NaN/Inf and were dropped.
    pub nonfinite: u64,
    /// Human-readable lines about what the estimator cannot produce.
    pub notes: Vec<String>,
    /// Rays traced (closest-hit and shadow).
    pub rays: u64,
    /// (passes, image after that many passes, seconds since the start),
    /// for each requested snapshot.
    pub snapshots: Vec<(u32, Image, f64)>,
    /// With `RenderSettings::classes`: the image of each path class (K + 1,
    /// "other" last), whose sum is `image` to the last rounding; else empty.
    pub classes: Vec<Image>,
    /// The pilot of `optimal` / `variance-aware` (None for the others);
    /// its time is part of the render's (and of the snapshots' times).
    pub pilot: Option<PilotTables>,
}

/// The strategies of the pyramid in a fixed order: n = 2..=max, s = 0..=n
/// (`Strategy::index` is the position in it).
pub fn pyramid_strategies(max_vertices: u32) -> Vec<Strategy> {
    Strategy::up_to(max_vertices as usize).collect()
}

/// A pyramid contribution of a light-side strategy (to a pixel of any
/// tile): slot, pixel within the destination tile, unweighted value and
/// MIS weight. The weighted value `value · weight` is recomputed where it
/// is added (the same product, so the same bits), and with the pyramid
/// these splats also carry the film's splats (24 bytes per splat instead
/// of 32 + 16).
#[derive(Clone, Copy)]
struct PyrSplat {
    value: Rgb,
    weight: f32,
    pixel: u32,
    slot: u16,
}

/// A light-side strategy's second-moment term (`Sink::second_moment`):
/// slot, pixel within the destination tile, term.
#[derive(Clone, Copy)]
struct OracleSplat {
    slot: u16,
    pixel: u32,
    m2: [f64; 3],
}

/// What one tile of one pass produced. The buffers live across passes
/// (cleared, capacity kept), so that a pass allocates nothing once the
/// first passes have grown them.
#[derive(Default)]
struct TileAcc {
    /// Eye-side sums of the tile's own pixels, weighted.
    own: Vec<[f64; 3]>,
    /// Splats by destination tile: (pixel within that tile, weighted).
    splats: Vec<Vec<(u32, Rgb)>>,
    /// Pyramid splats by destination tile. The tile's own pixels' eye-side
    /// strategies are accumulated in place (`TileSink::pyramid`).
    pyramid_splats: Vec<Vec<PyrSplat>>,
    /// Second-moment splats by destination tile (with the oracle).
    oracle_splats: Vec<Vec<OracleSplat>>,
    /// With path classes: eye-side sums per own pixel and class, and the
    /// class splats by destination tile (`classes`).
    class_own: Vec<[f64; 3]>,
    class_splats: Vec<Vec<ClassSplat>>,
    nonfinite: u64,
    rays: u64,
}

/// One tile's accumulators and path buffers, kept across passes.
#[derive(Default)]
struct TileWork {
    acc: TileAcc,
    scratch: Scratch,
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
    /// With the pyramid: the tile's pyramid sums (empty in a `Part::Splats`
    /// pass, which only splats) and the slots.
    pyramid_on: bool,
    pyramid: &'a mut [PyrSum],
    slot_of: &'a [u16],
    slots: usize,
    stride: usize,
    /// Path classes K (0: no split).
    classes: usize,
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
        match splat {
            Some(p) => {
                let p = p as usize;
                let (t, pixel) = (p / self.tile_pixels, (p % self.tile_pixels) as u32);
                self.acc.splats[t].push((pixel, weighted));
            }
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
                    // The film's splat too: `merge_into` adds `weighted`
                    // to the film from here, in the same order.
                    self.acc.pyramid_splats[t].push(PyrSplat {
                        value,
                        weight: weight as f32,
                        pixel,
                        slot,
                    });
                    return;
                }
                None => {
                    let idx = (self.own_index * self.slots + slot as usize) * self.stride;
                    for (acc, v) in self.pyramid[idx..idx + 2].iter_mut().zip(v) {
                        add_value(acc, v.to_array());
                    }
                }
            }
        }
        if weight == 0.0 || weighted == Rgb::ZERO {
            return;
        }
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

fn add(acc: &mut [f64; 3], v: Rgb) {
    acc[0] += v.x as f64;
    acc[1] += v.y as f64;
    acc[2] += v.z as f64;
}

fn to_image(w: u32, h: u32, sums: &[[f64; 3]], scale: f64) -> Image {
    Image {
        width: w,
        height: h,
        data: sums.iter().map(|&s| scaled(s, scale)).collect(),
    }
}

/// Adds one pass to destination tile `d` (its film rows `film`, its
/// pyramid sums `pyramid`): the sources in tile order, each with its own
/// pixels (if it is `d`) before its splats, which is the order of a serial
/// merge of whole tiles, so the sums do not depend on the thread count.
/// Not inlined, so that profiles name it.
#[inline(never)]
fn merge_into(
    d: usize,
    film: &mut [[f64; 3]],
    pyramid: &mut [PyrSum],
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
            let idx = (s.pixel as usize * slots + s.slot as usize) * stride;
            let weighted = s.value * s.weight;
            add_value(&mut pyramid[idx], s.value.to_array());
            add_value(&mut pyramid[idx + 1], weighted.to_array());
            if weighted != Rgb::ZERO {
                add(&mut film[s.pixel as usize], weighted);
            }
        }
        for s in &acc.oracle_splats[d] {
            let idx = (s.pixel as usize * slots + s.slot as usize) * stride + 2;
            add_term(&mut pyramid[idx], s.m2);
        }
    }
}

/// What every tile of every pass of one render shares.
struct RenderContext<'a> {
    plan: &'a Plan<'a>,
    seed: u64,
    w: u32,
    h: u32,
    ntiles: usize,
    slot_of: &'a [u16],
    slots: usize,
    stride: usize,
    classes: usize,
    pyramid_on: bool,
}

impl RenderContext<'_> {
    /// Pass `pass` of tile `t`: every pixel's sample, eye-side sums into
    /// `work` and `pyramid` (the tile's pyramid sums), splats bucketed by
    /// destination. Not inlined, so that profiles name it.
    #[inline(never)]
    fn render_tile(
        &self,
        pass: u32,
        t: usize,
        work: &mut TileWork,
        pyramid: &mut [PyrSum],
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
                    tile_pixels: (TILE_ROWS * w) as usize,
                    pyramid_on: self.pyramid_on,
                    pyramid: &mut *pyramid,
                    slot_of: self.slot_of,
                    slots: self.slots,
                    stride: self.stride,
                    classes: self.classes,
                };
                acc.rays +=
                    sample_pixel_part(self.plan, &mut sampler, px, py, scratch, &mut sink, part);
            }
        }
    }
}

/// Renders; `progress(k)` is called after each pass (k = passes done).
///
/// A pass has two parallel phases: the tiles render (eye-side sums into
/// their own buffers, splats bucketed by destination tile), then every
/// destination tile gathers what the pass sent it (`merge_into`).
pub fn render(
    scene: &Scene,
    estimator: &Estimator,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32) + Sync),
) -> RenderOutput {
    render_with(scene, estimator, settings, progress, false)
}

/// `render`; `pass_major_only`: the pyramid too in the pass-major loop
/// (tests: `tile_major` gives its bits).
fn render_with(
    scene: &Scene,
    estimator: &Estimator,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32) + Sync),
    pass_major_only: bool,
) -> RenderOutput {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let start = std::time::Instant::now();
    // The pilot first: its time is the estimator's.
    let tables = pilot::needs_pilot(estimator.rule()).then(|| {
        assert!(
            !settings.pyramid,
            "{}: the pyramid is not available for pilot-based estimators",
            estimator.name()
        );
        pilot::run(
            scene,
            estimator,
            settings.max_vertices,
            settings.seed,
            settings.pilot_spp,
        )
    });
    let mut plan = Plan::new(scene, estimator, settings.max_vertices, settings.pyramid);
    plan.pilot = tables.as_ref();
    #[cfg(feature = "negative-controls")]
    {
        plan.defect = settings.defect;
    }
    plan.oracle = settings.pyramid && settings.oracle;
    plan.classes = settings.classes.as_deref();
    let strategies = if settings.pyramid {
        pyramid_strategies(settings.max_vertices)
    } else {
        Vec::new()
    };
    let classes = plan.classes.map_or(0, |c| c.count());
    let layout = PyramidFilm::layout(&plan, &strategies, plan.oracle);
    let ctx = RenderContext {
        plan: &plan,
        seed: settings.seed,
        w,
        h,
        ntiles: h.div_ceil(TILE_ROWS) as usize,
        slot_of: &layout.slot_of,
        slots: layout.slots,
        stride: layout.stride,
        classes,
        pyramid_on: settings.pyramid,
    };
    // The pyramid renders tile-major (`tile_major`), path classes aside.
    let mut out = if settings.pyramid && classes == 0 && !pass_major_only {
        tile_major::render(&ctx, &strategies, settings, start, progress)
    } else {
        pass_major(&ctx, &strategies, settings, start, progress)
    };
    let mut notes = estimator.coverage_notes(
        cam.is_pinhole(),
        scene.has_delta_material(),
        settings.max_vertices,
    );
    if let Some(t) = &tables {
        out.nonfinite += t.nonfinite;
    }
    if out.nonfinite > 0 {
        notes.push(format!(
            "{} NaN/Inf contributions were dropped: this is a bug, please report it",
            out.nonfinite
        ));
    }
    RenderOutput {
        image: out.image,
        pyramid: out.pyramid,
        oracle: out.oracle,
        nonfinite: out.nonfinite,
        notes,
        rays: out.rays,
        snapshots: out.snapshots,
        classes: out.classes,
        pilot: tables,
    }
}

/// What a render loop produces (`RenderOutput` without the notes and the
/// pilot).
struct Rendered {
    image: Image,
    pyramid: Vec<(String, Image, Image)>,
    oracle: Vec<Image>,
    nonfinite: u64,
    rays: u64,
    snapshots: Vec<(u32, Image, f64)>,
    classes: Vec<Image>,
}

/// The pass-major loop: every pass renders every tile, then every tile
/// gathers what the pass sent it. With the pyramid (and path classes) its
/// sums are full-frame (`PyramidFilm`).
fn pass_major(
    ctx: &RenderContext,
    strategies: &[Strategy],
    settings: &RenderSettings,
    start: std::time::Instant,
    progress: &(dyn Fn(u32) + Sync),
) -> Rendered {
    let (w, h) = (ctx.w, ctx.h);
    let npix = (w * h) as usize;
    let mut film = written_zeros(npix, [0.0f64; 3]);
    let (mut nonfinite, mut rays) = (0u64, 0u64);
    let mut snapshots = Vec::new();
    let ntiles = ctx.ntiles;
    let tile_pixels = (TILE_ROWS * w) as usize;
    let mut pyr = PyramidFilm::new(ctx.plan, strategies, w, h, ctx.plan.oracle);
    let (slots, stride) = (pyr.slots, pyr.stride);
    let mut class_film = ClassFilm::new(npix, ctx.classes);
    let mut works: Vec<TileWork> = (0..ntiles).map(|_| TileWork::default()).collect();

    for pass in 0..settings.spp {
        // One tile per job: rayon otherwise splits a range only down to
        // about (range / 2·threads) unless a job is stolen, and with the
        // cost of rows varying over the image the last thread kept
        // finishing a chunk of 32 tiles alone (6% of a pass idle on 2
        // threads).
        works
            .par_iter_mut()
            .zip(pyr.tiles.par_iter_mut())
            .enumerate()
            .with_max_len(1)
            .for_each(|(t, (work, pyramid))| ctx.render_tile(pass, t, work, pyramid, Part::All));
        film.par_chunks_mut(tile_pixels)
            .zip(pyr.tiles.par_iter_mut())
            .enumerate()
            .with_max_len(1)
            .for_each(|(d, (film, pyramid))| merge_into(d, film, pyramid, &works, slots, stride));
        class_film.merge(&works, tile_pixels);
        for work in &works {
            nonfinite += work.acc.nonfinite;
            rays += work.acc.rays;
        }
        if settings.snapshots.contains(&(pass + 1)) {
            let k = pass + 1;
            snapshots.push((
                k,
                to_image(w, h, &film, 1.0 / k as f64),
                start.elapsed().as_secs_f64(),
            ));
        }
        progress(pass + 1);
    }
    drop(works);

    let scale = 1.0 / settings.spp.max(1) as f64;
    let (pyramid, oracle) = pyr.into_images(strategies, w, h, scale);
    Rendered {
        image: to_image(w, h, &film, scale),
        pyramid,
        oracle,
        nonfinite,
        rays,
        snapshots,
        classes: class_film.images(w, h, scale),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn furnace_render(threads: usize, est: &str) -> RenderOutput {
        let mut scene = crate::scene::builtin::furnace_with(0.5, 1.0, 0.2).unwrap();
        scene.camera = scene.camera.with_resolution(9, 7);
        let mut st = RenderSettings::new(4, 6, 3);
        st.snapshots = vec![2, 4, 9];
        st.pyramid = true;
        let est = Estimator::parse(est).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render(&scene, &est, &st, &|_| {}))
    }

    #[test]
    fn bit_identical_at_any_thread_count_and_snapshots_are_partial_images() {
        for est in ["balance", "lt", "pt"] {
            let a = furnace_render(1, est);
            let b = furnace_render(2, est);
            assert_eq!(a.image, b.image, "{est}");
            for (x, y) in a.pyramid.iter().zip(&b.pyramid) {
                assert_eq!(x, y, "{est}");
            }
            let ks: Vec<u32> = a.snapshots.iter().map(|s| s.0).collect();
            assert_eq!(ks, vec![2, 4]);
            assert_eq!(a.snapshots[1].1, a.image);
            assert_ne!(a.snapshots[0].1, a.image);
        }
    }

    /// The tile-major pyramid (`tile_major`) against the pass-major loop:
    /// the same bits for the image, every strategy, the oracle and the
    /// snapshots, with the splatted C[i,0] and, with a lens, C[i,−1].
    #[test]
    fn tile_major_pyramid_has_the_bits_of_the_pass_major_loop() {
        // The mirror spheres and the small bright light spread the
        // contributions over enough binades for the f64 sums to round, so
        // that an addition out of order shows (not so in the furnace).
        let mut scene = crate::scene::builtin::builtin("smallvcm-mirror").unwrap();
        scene.camera = scene.camera.with_resolution(16, 13);
        scene.camera.lens_radius = 0.2;
        let mut st = RenderSettings::new(6, 9, 5);
        st.snapshots = vec![2, 1, 7];
        st.pyramid = true;
        st.oracle = true;
        let est = Estimator::parse("balance").unwrap();
        let a = render_with(&scene, &est, &st, &|_| {}, false);
        let b = render_with(&scene, &est, &st, &|_| {}, true);
        assert_eq!(a.image, b.image);
        assert_eq!((a.rays, a.nonfinite), (b.rays, b.nonfinite));
        assert_eq!(a.pyramid, b.pyramid);
        assert_eq!(a.oracle, b.oracle);
        let snaps = |o: &RenderOutput| -> Vec<(u32, Image)> {
            o.snapshots.iter().map(|s| (s.0, s.1.clone())).collect()
        };
        assert_eq!(snaps(&a), snaps(&b));
        assert_eq!(a.snapshots.len(), 2);
        // Not vacuous: splats of both kinds and oracle terms arrived.
        let nonzero = |img: &Image| img.data.iter().any(|p| p[0] != 0.0);
        let any = |j: &str| {
            (a.pyramid.iter().zip(&a.oracle))
                .filter(|(p, _)| p.0.ends_with(j))
                .any(|(p, m2)| nonzero(&p.1) && nonzero(m2))
        };
        assert!(any(",-1]") && any(",0]") && any(",1]"));
        let plain = render(&scene, &est, &RenderSettings::new(6, 9, 5), &|_| {});
        assert_eq!(plain.image, a.image);
    }

    #[test]
    fn pyramid_index_matches_order() {
        for (k, st) in pyramid_strategies(7).into_iter().enumerate() {
            assert_eq!(st.index(), k);
        }
    }
}
