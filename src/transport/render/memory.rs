//! Which loop renders, by estimated memory (README "Memory of the pyramid").
//!
//! Bytes of state, for P pixels, S pyramid slots (strategies the plan
//! evaluates), stride k = 2 (3 with the oracle), L = max_vertices − 1
//! lengths, K path classes, N passes, T threads:
//!
//! - pass-major: f64 sums for the whole frame, 24 bytes per RGB sum:
//!   P·(1 + S·k + 4L (covariance) + K + L)·24, plus the f32 outputs the
//!   pyramid's do not replace and one pass of splats;
//! - tile-major: the larger of the kept splats and hit tapes (N × one
//!   pass's, 20 bytes per pyramid splat, 40 per oracle term, 20 per class
//!   splat, 4 per light-walk ray: counted in the pass-0 light walks of
//!   every 8th tile) and the f32 outputs
//!   P·(1 + S·k + L + K + L + snapshots)·12, plus T tiles in flight
//!   (their f64 sums).
//!
//! Tile-major is taken only when pass-major exceeds
//! `RenderSettings::pyramid_memory` and tile-major is estimated smaller:
//! it costs a second light walk per sample (whose rays only test the
//! primitive the first recorded, `transport::tape`). Both give the same
//! bits.

use super::covariance::CovLayout;
use super::pyramid::PyramidFilm;
use super::tile::PyrSplat;
use super::tile_major::splats_per_pass;
use super::{ClassSplat, Job, TILE_ROWS};

/// The default `RenderSettings::pyramid_memory`: 512 MiB (balance+pyramid
/// at 512², 11 vertices, 16 spp: pass-major ≈ 700 MB, so tile-major).
pub const DEFAULT_PYRAMID_MEMORY: u64 = 512 << 20;

/// `DEFAULT_PYRAMID_MEMORY`, or `$MISLAB_PYRAMID_MEMORY` MB when set (for
/// the commands without `--pyramid-memory`: `run`, `check`, `shard`).
///
/// # Panics
/// If the variable is set but not a number of MB.
pub(super) fn default_budget() -> u64 {
    match std::env::var("MISLAB_PYRAMID_MEMORY") {
        Err(_) => DEFAULT_PYRAMID_MEMORY,
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(mb) => mb.saturating_mul(1 << 20),
            Err(_) => panic!("MISLAB_PYRAMID_MEMORY='{v}': expected a number of MB"),
        },
    }
}

/// `$MISLAB_PYRAMID_LOOP` (`pass-major` or `tile-major`): the pyramid's
/// loop forced, whatever the estimates (for measurements and for checking
/// that both give the same bits, e.g. on the baseline renders).
///
/// # Panics
/// On another value.
fn forced_loop() -> Option<Loop> {
    let v = std::env::var("MISLAB_PYRAMID_LOOP").ok()?;
    match v.trim() {
        "pass-major" => Some(Loop::PassMajor),
        "tile-major" => Some(Loop::TileMajor),
        _ => panic!("MISLAB_PYRAMID_LOOP='{v}': expected pass-major or tile-major"),
    }
}

/// The render loops.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Loop {
    PassMajor,
    TileMajor,
}

/// Bytes of an f64 RGB sum, of an f32 RGB image pixel.
const SUM: f64 = 24.0;
const PIXEL: f64 = 12.0;

/// Every `SAMPLE_STEP`-th tile's pass-0 light walks count the splats.
const SAMPLE_STEP: usize = 8;

/// The per-pixel counts of one render: (f64 sums of the pass-major loop,
/// f64 sums of one tile-major tile per pixel, f32 outputs), per pixel.
struct PerPixel {
    pass_major_sums: f64,
    tile_sums: f64,
    outputs: f64,
    pyramid_outputs: f64,
}

fn per_pixel(job: &Job) -> PerPixel {
    let plan = job.plan(None);
    let layout = PyramidFilm::layout(&plan, &job.strategies, plan.oracle);
    let cov = CovLayout::new(&layout, &job.strategies, job.covariance()).lengths();
    let (s, k) = (layout.slots as f64, layout.stride as f64);
    let (l, c) = (job.lengths() as f64, job.classes() as f64);
    let snaps = (1..=job.settings.spp)
        .filter(|n| job.settings.snapshots.contains(n))
        .count() as f64;
    let tile_sums = 1.0 + s * k + 4.0 * cov as f64 + c + l;
    PerPixel {
        pass_major_sums: tile_sums * SUM,
        tile_sums: tile_sums * SUM,
        outputs: (1.0 + s * k + cov as f64 + c + l + snaps) * PIXEL,
        pyramid_outputs: s * k * PIXEL,
    }
}

/// Estimated peak bytes of state of (pass-major, tile-major); the second
/// needs the splat counts (light walks), so it is only estimated when
/// pass-major exceeds the budget.
fn pass_major_bytes(job: &Job, splats: Option<[f64; 4]>) -> f64 {
    let cam = &job.scene.camera;
    let p = cam.pixel_count() as f64;
    let pp = per_pixel(job);
    let one_pass = splats.map_or(0.0, splat_bytes);
    p * (pp.pass_major_sums + pp.outputs - pp.pyramid_outputs) + one_pass
}

/// Bytes of one pass of splats (pyramid, oracle, class: `s[0..3]`).
fn splat_bytes(s: [f64; 4]) -> f64 {
    let oracle = std::mem::size_of::<super::tile::OracleSplat>();
    s[0] * std::mem::size_of::<PyrSplat>() as f64
        + s[1] * oracle as f64
        + s[2] * std::mem::size_of::<ClassSplat>() as f64
}

fn tile_major_bytes(job: &Job, splats: [f64; 4]) -> f64 {
    let cam = &job.scene.camera;
    let p = cam.pixel_count() as f64;
    let pp = per_pixel(job);
    let tape = splats[3] * std::mem::size_of::<u32>() as f64;
    let kept = (splat_bytes(splats) + tape) * (job.settings.spp as f64 + 1.0);
    let in_flight = rayon::current_num_threads() as f64 * (TILE_ROWS * cam.width) as f64;
    kept.max(p * pp.outputs) + in_flight * pp.tile_sums
}

/// The loop of `job`: pass-major unless the pyramid's pass-major state
/// exceeds the budget and tile-major is estimated smaller; when the
/// budget was exceeded, a note that says so, with both estimates (for
/// `RenderOutput::notes`, which the commands print unless quiet).
pub(super) fn choose(job: &Job) -> (Loop, Option<String>) {
    let settings = job.settings;
    if !settings.pyramid || job.strategies.is_empty() {
        return (Loop::PassMajor, None);
    }
    if let Some(forced) = forced_loop() {
        return (forced, None);
    }
    let budget = settings.pyramid_memory as f64;
    if pass_major_bytes(job, None) <= budget {
        return (Loop::PassMajor, None);
    }
    let splats = splats_per_pass(job, SAMPLE_STEP);
    let (pm, tm) = (
        pass_major_bytes(job, Some(splats)),
        tile_major_bytes(job, splats),
    );
    let chosen = if tm < pm {
        Loop::TileMajor
    } else {
        Loop::PassMajor
    };
    let mb = |b: f64| b / (1u64 << 20) as f64;
    let note = format!(
        "pyramid: pass-major ~{:.0} MB of sums > budget {:.0} MB (--pyramid-memory); \
         tile-major ~{:.0} MB ({:.0} splats and {:.0} light-walk hits per pass): rendering {}",
        mb(pm),
        mb(budget),
        mb(tm),
        splats[0],
        splats[3],
        match chosen {
            Loop::TileMajor => "tile-major",
            Loop::PassMajor => "pass-major",
        }
    );
    (chosen, Some(note))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::transport::render::RenderSettings;
    use crate::transport::Estimator;

    /// The estimates follow the formulas of the module doc: pass-major is
    /// f64 sums per pixel × slot, tile-major grows with the passes.
    #[test]
    fn estimates_per_pixel_and_growth_with_passes() {
        let mut scene = crate::scene::builtin::builtin("smallvcm-mirror").unwrap();
        scene.camera = scene.camera.with_resolution(32, 16);
        let est = Estimator::parse("balance").unwrap();
        fn job<'a>(s: &'a Scene, e: &'a Estimator, st: &'a RenderSettings) -> Job<'a> {
            Job {
                scene: s,
                estimator: e,
                settings: st,
                strategies: super::super::pyramid_strategies(st.max_vertices),
                start: std::time::Instant::now(),
                progress: &|_| {},
            }
        }

        let mut st = RenderSettings::new(4, 6, 1);
        st.pyramid = true;
        let j = job(&scene, &est, &st);
        let plan = j.plan(None);
        let slots = PyramidFilm::layout(&plan, &j.strategies, false).slots as f64;
        let p = 32.0 * 16.0;
        // film + S·2 sums of 24 bytes, film image 12 bytes
        let expect = p * ((1.0 + 2.0 * slots) * 24.0 + 12.0);
        assert_eq!(pass_major_bytes(&j, None), expect);
        let splats = splats_per_pass(&j, 1);
        assert!(splats[0] > 0.0 && splats[1] == 0.0, "{splats:?}");
        // the hit tape: about one entry per light-walk ray, at least one
        // per pixel (every light walk traces its first ray)
        assert!(splats[3] >= p, "{splats:?}");
        let tm4 = tile_major_bytes(&j, splats);
        let pm = pass_major_bytes(&j, Some(splats));
        drop(j);
        let mut st_long = st.clone();
        st_long.spp = 4096;
        st_long.pyramid_memory = 0;
        let tm_long = tile_major_bytes(&job(&scene, &est, &st_long), splats);
        assert!(tm_long > tm4 && tm_long > pm, "{tm_long} {tm4} {pm}");
        // a zero budget takes tile-major when it is smaller, else not
        assert_eq!(choose(&job(&scene, &est, &st_long)).0, Loop::PassMajor);
        st.pyramid_memory = 0;
        let small = if tm4 < pm {
            Loop::TileMajor
        } else {
            Loop::PassMajor
        };
        let (chosen, note) = choose(&job(&scene, &est, &st));
        assert_eq!(chosen, small);
        assert_eq!(small, Loop::TileMajor, "{tm4} {pm}");
        // the choice is a note of the output (printed unless quiet) ...
        let note = note.expect("a note when the budget is exceeded");
        assert!(note.ends_with("rendering tile-major"), "{note}");
        st.pyramid_memory = u64::MAX;
        // ... and within the budget there is nothing to say
        assert_eq!(choose(&job(&scene, &est, &st)), (Loop::PassMajor, None));
    }
}
