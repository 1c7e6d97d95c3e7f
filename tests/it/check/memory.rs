//! Experiments of the check tests rendered in memory (the calibration
//! needs more than the harness's file writing allows in the CI budget):
//! per-pixel running sums over the runs and the store's quantities formed
//! from them.

use mislab::check::paired::RunBlocks;
use mislab::check::welch::Estimate;
use mislab::check::{CheckConfig, CheckInput, EstimatorData, StrategyData};
use mislab::image::Image;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::{render, Estimator, RenderSettings};

use super::harness::Size;

/// Per-pixel running sums over independent images.
struct Acc {
    w: u32,
    h: u32,
    n: u32,
    sum: Vec<[f64; 3]>,
    sq: Vec<[f64; 3]>,
}

impl Acc {
    fn new(w: u32, h: u32) -> Acc {
        let n = (w * h) as usize;
        Acc {
            w,
            h,
            n: 0,
            sum: vec![[0.0; 3]; n],
            sq: vec![[0.0; 3]; n],
        }
    }
    fn add(&mut self, img: &Image) {
        self.n += 1;
        for (k, p) in img.data.iter().enumerate() {
            for (c, &v) in p.iter().enumerate() {
                let v = v as f64;
                self.sum[k][c] += v;
                self.sq[k][c] += v * v;
            }
        }
    }
    /// Run mean and the variance of the mean (one-image variance / n).
    fn estimate(&self) -> Estimate {
        let n = self.n as f64;
        let mut mean = Image::new(self.w, self.h);
        let mut var = Image::new(self.w, self.h);
        for k in 0..self.sum.len() {
            for c in 0..3 {
                let m = self.sum[k][c] / n;
                mean.data[k][c] = m as f32;
                var.data[k][c] = ((self.sq[k][c] - n * m * m) / (n - 1.0)).max(0.0) as f32;
            }
        }
        Estimate::from_runs(mean, &var, self.n)
    }
}

/// An experiment of `size` on `scene` rendered in memory: every
/// estimator R runs, the pyramid from the runs of balance, the balance
/// reference in 16 batches.
pub(crate) fn memory_input(
    scene_name: &str,
    size: Size,
    estimators: &[&str],
    seed: u64,
) -> CheckInput {
    let mut scene = mislab::scene::load_scene(scene_name).unwrap();
    scene.camera = scene.camera.with_resolution(size.res, size.res);
    if scene_name == "furnace" {
        scene.camera.lens_radius = 0.3;
    }
    let (w, h, mv) = (size.res, size.res, size.max_vertices);
    let strategies = pyramid_strategies(mv);
    let mut pyramid = Vec::new();
    let mut data = Vec::new();
    let k = CheckConfig::default().block_side(size.runs, size.spp, w, h);
    let mut run_blocks = RunBlocks::new(w, h, k, strategies.len());
    for (e, name) in estimators.iter().enumerate() {
        let est = Estimator::parse(name).unwrap();
        let with_pyramid = *name == "balance";
        let mut acc = Acc::new(w, h);
        let mut un: Vec<Acc> = strategies.iter().map(|_| Acc::new(w, h)).collect();
        let mut wt: Vec<Acc> = strategies.iter().map(|_| Acc::new(w, h)).collect();
        let mut m2: Vec<Acc> = strategies.iter().map(|_| Acc::new(w, h)).collect();
        let mut nonfinite = 0;
        for r in 0..size.runs {
            let mut st = RenderSettings::new(size.spp, mv, seed * 7919 + 100 * e as u64 + r as u64);
            st.pyramid = with_pyramid;
            st.oracle = with_pyramid;
            let out = render(&scene, &est, &st, &|_| {});
            nonfinite += out.nonfinite;
            acc.add(&out.image);
            for (k, (_, u, wi)) in out.pyramid.iter().enumerate() {
                un[k].add(u);
                wt[k].add(wi);
            }
            for (k, o) in out.oracle.iter().enumerate() {
                m2[k].add(o);
            }
            if with_pyramid {
                let images: Vec<_> = out.pyramid.iter().map(|(_, u, w)| (u, w)).collect();
                run_blocks.push_run(&images);
            }
        }
        if with_pyramid {
            for (k, &st) in strategies.iter().enumerate() {
                pyramid.push(StrategyData {
                    i: st.i(),
                    j: st.j(),
                    unweighted: un[k].estimate(),
                    weighted: Some(wt[k].estimate()),
                    second_moment: Some(m2[k].estimate().mean),
                });
            }
        }
        data.push(EstimatorData {
            name: name.to_string(),
            estimate: acc.estimate(),
            max_sample: None,
            nonfinite,
        });
    }
    let balance = Estimator::parse("balance").unwrap();
    let mut reference = Acc::new(w, h);
    for b in 0..16 {
        let st = RenderSettings::new(size.ref_spp / 16, mv, seed * 7919 + 50_000 + b);
        reference.add(&render(&scene, &balance, &st, &|_| {}).image);
    }
    let facts = scene.facts();
    let mut input = CheckInput {
        experiment: "memory".into(),
        scene: scene_name.into(),
        width: w,
        height: h,
        max_vertices: mv,
        runs: size.runs,
        spp: size.spp,
        pinhole: scene.camera.is_pinhole(),
        reference: Some(("balance".into(), reference.estimate())),
        estimators: data,
        pyramid,
        has_delta: Some(facts.has_delta),
        delta_lights: facts.delta_lights,
        furnace: facts.analytic,
        run_blocks: Some(run_blocks),
        notes: Vec::new(),
        classes: Vec::new(),
    };
    input.apply_oracle();
    input
}
