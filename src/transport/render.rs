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
//! each tile's splats are merged into the film in tile order after the
//! pass: the result is bit-identical at any thread count.

use rayon::prelude::*;

use crate::image::Image;
use crate::math::Rgb;
use crate::rng::Sampler;
use crate::scene::Scene;

use super::bdpt::{sample_pixel, Defect, Plan, Scratch, Sink};
use super::Estimator;

/// Rows per tile.
const TILE_ROWS: u32 = 4;

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub spp: u32,
    pub max_vertices: u32,
    pub seed: u64,
    /// Also accumulate every strategy C[i,j] separately.
    pub pyramid: bool,
    /// With `pyramid`: also accumulate, for every strategy, the
    /// balance-mixture estimate of the second moment E[X²] of one pass's
    /// pixel estimate X of that strategy alone (`bdpt::oracle_terms`), the
    /// variance oracle of `check`.
    pub oracle: bool,
    /// Pass counts after which the image so far is kept (for convergence
    /// curves: the image after k passes is an independent-run estimate
    /// with k spp). Counts above `spp` are ignored.
    pub snapshots: Vec<u32>,
    /// A deliberate defect for negative-control tests; `Defect::None`
    /// everywhere else (no spec or flag can set it).
    #[doc(hidden)]
    pub defect: Defect,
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
            defect: Defect::None,
        }
    }
}

pub struct RenderOutput {
    pub image: Image,
    /// (strategy name like "C[0,1]", unweighted image, weighted image).
    pub pyramid: Vec<(String, Image, Image)>,
    /// With `RenderSettings::oracle`: per pyramid strategy (same order),
    /// the mean over passes of the second-moment estimate E[X²]; else empty.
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
}

/// The strategies of the pyramid in a fixed order: n = 2..=max, s = 0..=n.
pub fn pyramid_strategies(max_vertices: u32) -> Vec<(i32, i32)> {
    let mut v = Vec::new();
    for n in 2..=max_vertices as i32 {
        for i in -1..n {
            v.push((i, n - 2 - i));
        }
    }
    v
}

#[inline]
fn pyramid_index(i: i32, j: i32) -> usize {
    let n = (i + j + 2) as usize;
    // strategies of lengths 2..n-1 come first: Σ_{m=2}^{n-1} (m+1) = (n−2)(n+3)/2
    (n - 2) * (n + 3) / 2 + (i + 1) as usize
}

/// What one tile of one pass produced.
struct TileOut {
    /// Eye-side sums of the tile's own pixels, weighted.
    own: Vec<[f64; 3]>,
    splats: Vec<(u32, Rgb)>,
    /// Pyramid contributions splatted to other pixels: (slot, pixel,
    /// unweighted, weighted). The tile's own pixels are accumulated in
    /// place (`TileSink::pyramid`).
    pyramid_splats: Vec<(u16, u32, Rgb, Rgb)>,
    /// Oracle terms splatted to other pixels: (slot, pixel, E[X²] term).
    oracle_splats: Vec<(u16, u32, [f64; 3])>,
    nonfinite: u64,
    rays: u64,
}

/// Where the pyramid of one render is accumulated. Strategies the plan
/// never evaluates (C[i,−1] with a pinhole camera) get no slot and come
/// out as zero images. Each tile owns the sums of its own pixels,
/// pixel-major: `[(pixel_in_tile · slots + slot) · stride + {0:
/// unweighted, 1: weighted, 2: oracle second moment}]` (stride 2, or 3
/// with the oracle), so that a worker adds its eye-side contributions in
/// place and one pixel's strategies share cache lines.
struct PyramidFilm {
    /// Slot of each strategy of `pyramid_strategies`, `NO_SLOT` if none.
    slot_of: Vec<u16>,
    slots: usize,
    stride: usize,
    tiles: Vec<Vec<[f64; 3]>>,
}

const NO_SLOT: u16 = u16::MAX;

impl PyramidFilm {
    /// Sums for the tiles of `TILE_ROWS` rows of a `w` × `h` image.
    fn new(plan: &Plan, strategies: &[(i32, i32)], w: u32, h: u32, oracle: bool) -> Self {
        let stride = if oracle { 3 } else { 2 };
        let mut slots = 0;
        let slot_of = strategies
            .iter()
            .map(|&(i, j)| {
                if plan.needs(i, j) {
                    slots += 1;
                    (slots - 1) as u16
                } else {
                    NO_SLOT
                }
            })
            .collect();
        let tiles = (0..h.div_ceil(TILE_ROWS))
            .map(|t| {
                let rows = (h - t * TILE_ROWS).min(TILE_ROWS);
                let len = if strategies.is_empty() {
                    0
                } else {
                    (rows * w) as usize * slots * stride
                };
                vec![[0.0; 3]; len]
            })
            .collect();
        PyramidFilm {
            slot_of,
            slots,
            stride,
            tiles,
        }
    }

    /// Converts to (name, unweighted, weighted) images and the oracle
    /// images (empty without the oracle), freeing each tile's sums once
    /// copied (the peak memory stays that of the sums).
    fn into_images(
        self,
        strategies: &[(i32, i32)],
        w: u32,
        h: u32,
        scale: f64,
    ) -> (Vec<(String, Image, Image)>, Vec<Image>) {
        let mut imgs: Vec<(String, Image, Image)> = strategies
            .iter()
            .map(|&(i, j)| (format!("C[{i},{j}]"), Image::new(w, h), Image::new(w, h)))
            .collect();
        let oracle = self.stride == 3;
        let mut m2: Vec<Image> = if oracle {
            strategies.iter().map(|_| Image::new(w, h)).collect()
        } else {
            Vec::new()
        };
        let st = self.stride;
        let tile_pixels = (TILE_ROWS * w) as usize;
        let used: Vec<(usize, usize)> = (self.slot_of.iter().enumerate())
            .filter(|&(_, &slot)| slot != NO_SLOT)
            .map(|(k, &slot)| (k, slot as usize))
            .collect();
        for (t, sums) in self.tiles.into_iter().enumerate() {
            let base = t * tile_pixels;
            // Pixel-major reads follow the layout (sequential memory).
            for (q, px) in sums.chunks_exact(st * self.slots.max(1)).enumerate() {
                for &(k, slot) in &used {
                    let (_, u, wt) = &mut imgs[k];
                    u.data[base + q] = scaled(px[st * slot], scale);
                    wt.data[base + q] = scaled(px[st * slot + 1], scale);
                    if oracle {
                        m2[k].data[base + q] = scaled(px[st * slot + 2], scale);
                    }
                }
            }
        }
        (imgs, m2)
    }
}

fn scaled(s: [f64; 3], scale: f64) -> [f32; 3] {
    [
        (s[0] * scale) as f32,
        (s[1] * scale) as f32,
        (s[2] * scale) as f32,
    ]
}

struct TileSink<'a> {
    out: &'a mut TileOut,
    own_index: usize,
    /// The tile's pyramid sums (empty without the pyramid) and the slots.
    pyramid: &'a mut [[f64; 3]],
    slot_of: &'a [u16],
    slots: usize,
    stride: usize,
}

impl Sink for TileSink<'_> {
    fn second_moment(&mut self, i: i32, j: i32, splat: Option<u32>, m2: [f64; 3]) {
        if !m2.iter().all(|x| x.is_finite()) {
            self.out.nonfinite += 1;
            return;
        }
        let slot = self.slot_of[pyramid_index(i, j)];
        if slot == NO_SLOT {
            return;
        }
        match splat {
            Some(p) => self.out.oracle_splats.push((slot, p, m2)),
            None => {
                let idx = (self.own_index * self.slots + slot as usize) * self.stride + 2;
                add64(&mut self.pyramid[idx], m2);
            }
        }
    }

    fn add(&mut self, i: i32, j: i32, splat: Option<u32>, value: Rgb, weight: f64) {
        let weighted = value * weight as f32;
        if !value.is_finite() || !weighted.is_finite() {
            self.out.nonfinite += 1;
            return;
        }
        if !self.pyramid.is_empty() {
            let slot = self.slot_of[pyramid_index(i, j)];
            match splat {
                Some(p) => self.out.pyramid_splats.push((slot, p, value, weighted)),
                None => {
                    let idx = (self.own_index * self.slots + slot as usize) * self.stride;
                    add(&mut self.pyramid[idx], value);
                    add(&mut self.pyramid[idx + 1], weighted);
                }
            }
        }
        if weight == 0.0 {
            return;
        }
        match splat {
            Some(p) => self.out.splats.push((p, weighted)),
            None => add(&mut self.out.own[self.own_index], weighted),
        }
    }
}

fn add64(acc: &mut [f64; 3], v: [f64; 3]) {
    acc[0] += v[0];
    acc[1] += v[1];
    acc[2] += v[2];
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

/// Renders; `progress(k)` is called after each pass (k = passes done).
pub fn render(
    scene: &Scene,
    estimator: &Estimator,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32) + Sync),
) -> RenderOutput {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let npix = cam.pixel_count();
    let mut plan = Plan::new(scene, estimator, settings.max_vertices, settings.pyramid);
    plan.defect = settings.defect;
    plan.oracle = settings.pyramid && settings.oracle;
    let strategies = if settings.pyramid {
        pyramid_strategies(settings.max_vertices)
    } else {
        Vec::new()
    };
    let mut film = vec![[0.0f64; 3]; npix];
    let (mut nonfinite, mut rays) = (0u64, 0u64);
    let mut snapshots = Vec::new();
    let start = std::time::Instant::now();
    let tiles: Vec<u32> = (0..h.div_ceil(TILE_ROWS)).collect();
    let tile_pixels = (TILE_ROWS * w) as usize;
    let mut pyr = PyramidFilm::new(&plan, &strategies, w, h, plan.oracle);
    let (slot_of, slots, stride) = (pyr.slot_of.clone(), pyr.slots, pyr.stride);

    for pass in 0..settings.spp {
        let outs: Vec<TileOut> = tiles
            .par_iter()
            .zip(pyr.tiles.par_iter_mut())
            .map(|(&t, pyramid)| {
                let (y0, y1) = (t * TILE_ROWS, ((t + 1) * TILE_ROWS).min(h));
                let mut out = TileOut {
                    own: vec![[0.0; 3]; ((y1 - y0) * w) as usize],
                    splats: Vec::new(),
                    pyramid_splats: Vec::new(),
                    oracle_splats: Vec::new(),
                    nonfinite: 0,
                    rays: 0,
                };
                let mut scratch = Scratch::default();
                for py in y0..y1 {
                    for px in 0..w {
                        let pixel = py * w + px;
                        let mut sampler = Sampler::new(&[settings.seed, pass as u64, pixel as u64]);
                        let own_index = ((py - y0) * w + px) as usize;
                        let mut sink = TileSink {
                            out: &mut out,
                            own_index,
                            pyramid: &mut pyramid[..],
                            slot_of: &slot_of,
                            slots,
                            stride,
                        };
                        let r = sample_pixel(&plan, &mut sampler, px, py, &mut scratch, &mut sink);
                        out.rays += r;
                    }
                }
                out
            })
            .collect();
        // Merge in tile order: deterministic at any thread count.
        for (t, out) in tiles.iter().zip(outs) {
            let base = (t * TILE_ROWS * w) as usize;
            for (k, v) in out.own.iter().enumerate() {
                for c in 0..3 {
                    film[base + k][c] += v[c];
                }
            }
            for (p, v) in out.splats {
                add(&mut film[p as usize], v);
            }
            for (slot, p, u, wt) in out.pyramid_splats {
                let (pt, q) = (p as usize / tile_pixels, p as usize % tile_pixels);
                let idx = (q * slots + slot as usize) * stride;
                add(&mut pyr.tiles[pt][idx], u);
                add(&mut pyr.tiles[pt][idx + 1], wt);
            }
            for (slot, p, m2) in out.oracle_splats {
                let (pt, q) = (p as usize / tile_pixels, p as usize % tile_pixels);
                add64(
                    &mut pyr.tiles[pt][(q * slots + slot as usize) * stride + 2],
                    m2,
                );
            }
            nonfinite += out.nonfinite;
            rays += out.rays;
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

    let scale = 1.0 / settings.spp.max(1) as f64;
    let (pyramid, oracle) = pyr.into_images(&strategies, w, h, scale);
    let mut notes = estimator.coverage_notes(
        cam.is_pinhole(),
        scene.has_delta_material(),
        settings.max_vertices,
    );
    if nonfinite > 0 {
        notes.push(format!(
            "{nonfinite} NaN/Inf contributions were dropped: this is a bug, please report it"
        ));
    }
    RenderOutput {
        image: to_image(w, h, &film, scale),
        pyramid,
        oracle,
        nonfinite,
        notes,
        rays,
        snapshots,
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

    #[test]
    fn pyramid_index_matches_order() {
        for (k, (i, j)) in pyramid_strategies(7).into_iter().enumerate() {
            assert_eq!(pyramid_index(i, j), k);
        }
    }
}
