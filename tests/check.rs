//! Calibration and power of `mislab::check` (issue 5).
//!
//! Significance: every check runs at the family-wise level α = 0.01 (the
//! default) unless a test says otherwise; the calibration test also runs
//! at α = 0.1. All seeds are fixed.

use mislab::check::stats::Estimate;
use mislab::check::{check, CheckConfig, CheckInput, EstimatorData, StrategyData};
use mislab::image::Image;
use mislab::scene::Scene;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::{render, Estimator, RenderSettings};

/// A small experiment rendered in memory (the store's quantities).
struct Exp {
    scene_name: &'static str,
    size: u32,
    max_vertices: u32,
    spp: u32,
    runs: u32,
    ref_spp: u32,
    batches: u32,
    estimators: Vec<&'static str>,
    pyramid: bool,
    seed: u64,
}

/// Per-pixel running sums over independent images.
struct Acc {
    w: u32,
    h: u32,
    n: u32,
    sum: Vec<[f64; 3]>,
    sq: Vec<[f64; 3]>,
    max: Vec<[f32; 3]>,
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
            max: vec![[f32::MIN; 3]; n],
        }
    }
    fn add(&mut self, img: &Image) {
        self.n += 1;
        for (k, p) in img.data.iter().enumerate() {
            for c in 0..3 {
                let v = p[c] as f64;
                self.sum[k][c] += v;
                self.sq[k][c] += v * v;
                self.max[k][c] = self.max[k][c].max(p[c]);
            }
        }
    }
    fn image(&self, f: impl Fn(usize, usize) -> f64) -> Image {
        let mut img = Image::new(self.w, self.h);
        for (k, p) in img.data.iter_mut().enumerate() {
            for (c, v) in p.iter_mut().enumerate() {
                *v = f(k, c) as f32;
            }
        }
        img
    }
    /// (mean, variance of one image) over the added images.
    fn estimate(&self) -> Estimate {
        let n = self.n as f64;
        let mean = self.image(|k, c| self.sum[k][c] / n);
        let var = self.image(|k, c| {
            let m = self.sum[k][c] / n;
            ((self.sq[k][c] - n * m * m) / (n - 1.0)).max(0.0)
        });
        Estimate::from_runs(mean, &var, self.n)
    }
    fn max_image(&self) -> Image {
        self.image(|k, c| self.max[k][c] as f64)
    }
}

fn scene_of(name: &str, size: u32) -> Scene {
    let mut s = mislab::scene::load_scene(name).unwrap();
    s.camera = s.camera.with_resolution(size, size);
    s
}

/// Renders the experiment; `defect` applies to the estimators and the
/// pyramid, never to the reference.
fn run(e: &Exp, defect: Defect) -> CheckInput {
    let scene = scene_of(e.scene_name, e.size);
    let (w, h) = (e.size, e.size);
    let mut estimators = Vec::new();
    let mut nonfinite = 0;
    for (ei, name) in e.estimators.iter().enumerate() {
        let est = Estimator::parse(name).unwrap();
        let mut acc = Acc::new(w, h);
        for r in 0..e.runs {
            let seed = e.seed * 1_000_003 + 1000 * ei as u64 + r as u64;
            let mut st = RenderSettings::new(e.spp, e.max_vertices, seed);
            st.defect = defect;
            let out = render(&scene, &est, &st, &|_| {});
            nonfinite += out.nonfinite;
            acc.add(&out.image);
        }
        estimators.push(EstimatorData {
            name: name.to_string(),
            estimate: acc.estimate(),
            max_sample: Some(acc.max_image()),
            nonfinite,
        });
    }
    let balance = Estimator::parse("balance").unwrap();
    let mut reference = Acc::new(w, h);
    for b in 0..e.batches {
        let seed = e.seed * 1_000_003 + 900_000 + b as u64;
        let st = RenderSettings::new(e.ref_spp / e.batches, e.max_vertices, seed);
        reference.add(&render(&scene, &balance, &st, &|_| {}).image);
    }
    let reference = reference.estimate();
    // variance of the mean of B batches = s²_batch / B: from_runs did that
    let mut pyramid = Vec::new();
    if e.pyramid {
        let strategies = pyramid_strategies(e.max_vertices);
        let mut un: Vec<Acc> = strategies.iter().map(|_| Acc::new(w, h)).collect();
        let mut wt: Vec<Acc> = strategies.iter().map(|_| Acc::new(w, h)).collect();
        for r in 0..e.runs {
            let seed = e.seed * 1_000_003 + 500_000 + r as u64;
            let mut st = RenderSettings::new(e.spp, e.max_vertices, seed);
            st.pyramid = true;
            st.defect = defect;
            let out = render(&scene, &balance, &st, &|_| {});
            for (k, (_, u, wi)) in out.pyramid.iter().enumerate() {
                un[k].add(u);
                wt[k].add(wi);
            }
        }
        for (k, &(i, j)) in strategies.iter().enumerate() {
            pyramid.push(StrategyData {
                i,
                j,
                unweighted: un[k].estimate(),
                weighted: Some(wt[k].estimate()),
            });
        }
    }
    let mut notes = Vec::new();
    let (has_delta, furnace) = mislab::check::data::scene_facts(e.scene_name, &mut notes);
    CheckInput {
        experiment: "test".into(),
        scene: e.scene_name.into(),
        width: w,
        height: h,
        max_vertices: e.max_vertices,
        runs: e.runs,
        spp: e.spp,
        pinhole: scene.camera.is_pinhole(),
        reference: Some(("balance".into(), reference)),
        estimators,
        pyramid,
        has_delta,
        furnace,
        notes,
    }
}

fn quick_cornell(seed: u64) -> Exp {
    Exp {
        scene_name: "cornell",
        size: 32,
        max_vertices: 5,
        spp: 8,
        runs: 8,
        ref_spp: 256,
        batches: 16,
        estimators: vec!["nee", "balance"],
        pyramid: true,
        seed,
    }
}

#[test]
#[ignore]
fn probe() {
    let t = std::time::Instant::now();
    let input = run(&quick_cornell(1), Defect::None);
    println!("render {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let r = check(&input, &CheckConfig::default());
    println!("check {:?}", t.elapsed());
    println!("{}", r.table());
}

#[test]
#[ignore]
fn probe_block() {
    use mislab::check::stats::{block_moment, Block};
    let mut e = quick_cornell(1);
    e.runs = 32;
    let input = run(&e, Defect::None);
    for bx in [
        Block {
            x: 16,
            y: 24,
            w: 8,
            h: 8,
        },
        Block {
            x: 8,
            y: 8,
            w: 8,
            h: 8,
        },
    ] {
        for s in input.pyramid.iter().filter(|s| s.n() == 3 || s.n() == 5) {
            let m = block_moment(&s.unweighted, &bx, 0);
            println!(
                "{:?} {} mean {:.5} se {:.5}",
                (bx.x, bx.y),
                s.name(),
                m.mean,
                m.var.sqrt()
            );
        }
    }
    let r = check(&input, &CheckConfig::default());
    println!("{}", r.table());
}
