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
//! thread count, so the result is bit-identical.
//!
//! Two loops give these bits. `pass_major` keeps every sum full-frame; with
//! the pyramid that is f64 sums per pixel × strategy (48 bytes, 72 with
//! the oracle, README "Memory of the pyramid"). `tile_major` first traces every
//! pass's light walks and keeps their splats by destination tile, then
//! renders each tile's passes, so that its sums exist only for the tiles
//! in flight, at the cost of a second light walk per sample. `memory`
//! estimates both peaks and picks the loop (`RenderSettings::
//! pyramid_memory`).
//!
//! Files: `tile` (one tile of one pass: the sink and the tile's
//! accumulators), `pass_major`, `tile_major`, `memory`, and the films
//! `pyramid`, `covariance`, `classes`.

use crate::image::Image;
use crate::lpe::PathClasses;
use crate::math::Rgb;
use crate::scene::Scene;

#[cfg(feature = "negative-controls")]
use super::bdpt::Defect;
use super::bdpt::Plan;
use super::pilot::{self, PilotTables};
use super::strategy::Strategy;
use super::Estimator;

mod classes;
mod covariance;
mod memory;
mod pass_major;
mod pyramid;
#[cfg(test)]
mod tests;
mod tile;
mod tile_major;
use classes::ClassSplat;
use memory::Loop;
pub use memory::DEFAULT_PYRAMID_MEMORY;
use pyramid::{scaled, written_zeros};
use tile::{TileAcc, TileWork};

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
    /// Also accumulate the estimator's image of every path length n =
    /// 2..=max_vertices (its weighted contributions of that length;
    /// `RenderOutput::lengths`).
    pub lengths: bool,
    /// With `pyramid`: also estimate, per pixel and length, the covariance
    /// of the strategies of that length from the passes of this run
    /// (`RenderOutput::covariance`, `pyramid::CovarianceFilm`).
    pub covariance: bool,
    /// With `pyramid`: the memory budget in bytes of the pass-major loop's
    /// state (`memory`; default `DEFAULT_PYRAMID_MEMORY` or
    /// `$MISLAB_PYRAMID_MEMORY` MB, CLI
    /// `--pyramid-memory MB`). Above it, the render is tile-major when
    /// that is estimated smaller. The bits are the same either way.
    pub pyramid_memory: u64,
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
            lengths: false,
            covariance: false,
            pyramid_memory: memory::default_budget(),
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
    /// for each requested snapshot (tile-major: when its last tile had
    /// done that many passes).
    pub snapshots: Vec<(u32, Image, f64)>,
    /// With `RenderSettings::classes`: the image of each path class (K + 1,
    /// "other" last), whose sum is `image` to the last rounding; else empty.
    pub classes: Vec<Image>,
    /// The pilot of `optimal` / `variance-aware` (None for the others);
    /// its time is part of the render's (and of the snapshots' times).
    pub pilot: Option<PilotTables>,
    /// With `RenderSettings::lengths`: the image of each path length n =
    /// 2..=max_vertices (index n − 2), whose sum is `image` to the last
    /// rounding; else empty.
    pub lengths: Vec<Image>,
    /// With `RenderSettings::covariance` (and the pyramid, spp ≥ 2): per
    /// length n = 2..=max (index n − 2), per pixel, the in-pass estimate
    /// of Σ_{s≠s'} Cov(Y_s, Y_s') of this run's image (Y_s: the weighted
    /// image of strategy s of length n); else empty.
    pub covariance: Vec<Image>,
}

/// The strategies of the pyramid in a fixed order: n = 2..=max, s = 0..=n
/// (`Strategy::index` is the position in it).
pub fn pyramid_strategies(max_vertices: u32) -> Vec<Strategy> {
    Strategy::up_to(max_vertices as usize).collect()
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
    lengths: Vec<Image>,
    covariance: Vec<Image>,
}

/// One render's inputs, shared by the loops.
struct Job<'a> {
    scene: &'a Scene,
    estimator: &'a Estimator,
    settings: &'a RenderSettings,
    /// `pyramid_strategies` with the pyramid, else empty.
    strategies: Vec<Strategy>,
    start: std::time::Instant,
    progress: &'a (dyn Fn(u32) + Sync),
}

impl Job<'_> {
    /// The plan of the render, with the pilot `tables`.
    fn plan<'b>(&'b self, tables: Option<&'b PilotTables>) -> Plan<'b> {
        let settings = self.settings;
        #[allow(unused_mut)]
        let mut plan = Plan::new(
            self.scene,
            self.estimator,
            settings.max_vertices,
            settings.pyramid,
        );
        #[cfg(feature = "negative-controls")]
        {
            plan.defect = settings.defect;
        }
        plan.oracle = settings.pyramid && settings.oracle;
        plan.classes = settings.classes.as_deref();
        plan.pilot = tables;
        plan
    }

    /// Lengths of the per-length film (0: none).
    fn lengths(&self) -> usize {
        if self.settings.lengths {
            self.settings.max_vertices.saturating_sub(1) as usize
        } else {
            0
        }
    }

    /// Path classes K of the class film (0: none).
    fn classes(&self) -> usize {
        self.settings.classes.as_ref().map_or(0, |c| c.count())
    }

    /// Whether the in-pass covariance is estimated (pyramid, ≥ 2 passes).
    fn covariance(&self) -> bool {
        let s = self.settings;
        s.pyramid && s.covariance && s.spp >= 2
    }

    /// The covariance's N − 1 (the negative control changes it).
    fn bessel(&self) -> f64 {
        #[allow(unused_mut)]
        let mut bessel = self.settings.spp.max(2) as f64 - 1.0;
        #[cfg(feature = "negative-controls")]
        if self.settings.defect == Defect::CovarianceWithoutBessel {
            bessel = self.settings.spp as f64;
        }
        bessel
    }
}

/// Renders; `progress(k)` is called after each pass (k = passes done; in
/// the tile-major loop, as the tiles that have done all passes reach
/// k/spp of the image).
///
/// The loop (`memory`): pass-major, unless the pyramid's pass-major state
/// would exceed `settings.pyramid_memory` and the tile-major one is
/// estimated smaller (said on stderr). Both give the same bits.
pub fn render(
    scene: &Scene,
    estimator: &Estimator,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32) + Sync),
) -> RenderOutput {
    render_with(scene, estimator, settings, progress, None)
}

/// `render`, with the loop forced (tests: both loops give the same bits).
fn render_with(
    scene: &Scene,
    estimator: &Estimator,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32) + Sync),
    force: Option<Loop>,
) -> RenderOutput {
    let cam = &scene.camera;
    let start = std::time::Instant::now();
    // The pilot first: its time is the estimator's.
    let progressive = matches!(
        estimator.rule(),
        Some(super::mis::Combination::Optimal {
            progressive: true,
            ..
        })
    );
    let (mut tables, mut moments) = match pilot::needs_pilot(estimator.rule()) {
        false => (None, None),
        true => {
            assert!(
                !settings.pyramid,
                "{}: the pyramid is not available for pilot-based estimators",
                estimator.name()
            );
            let (t, m) = pilot::run_keeping(
                scene,
                estimator,
                settings.max_vertices,
                settings.seed,
                settings.pilot_spp,
            );
            (Some(t), progressive.then_some(m))
        }
    };
    let job = Job {
        scene,
        estimator,
        settings,
        strategies: if settings.pyramid {
            pyramid_strategies(settings.max_vertices)
        } else {
            Vec::new()
        },
        start,
        progress,
    };
    let (chosen, loop_note) = match force {
        Some(l) => (l, None),
        None => memory::choose(&job),
    };
    let (mut out, pilot_seconds) = match chosen {
        Loop::PassMajor => pass_major::render(&job, &mut tables, moments.as_mut()),
        Loop::TileMajor => (tile_major::render(&job), 0.0),
    };
    let mut notes = estimator.coverage_notes(
        cam.is_pinhole(),
        scene.has_delta_material(),
        scene.lights.has_delta(),
        settings.max_vertices,
    );
    notes.extend(loop_note);
    if let Some(t) = tables.as_mut() {
        out.nonfinite += t.nonfinite;
        t.seconds += pilot_seconds;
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
        lengths: out.lengths,
        covariance: out.covariance,
    }
}
