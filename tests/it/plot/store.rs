//! The synthetic results store the plot tests draw from: a small
//! experiment's summary, reference, estimator images, pyramid and
//! check.json written without rendering.

use std::fs;
use std::path::Path;

use mislab::experiment::results::{
    ConvergencePoint, EstimatorSummary, PyramidSummary, ReferenceInfo, StrategySummary, Summary,
    Timing,
};
use mislab::image::{write_exr, Image};
use mislab::rng::Sampler;

pub(super) const W: u32 = 24;
pub(super) const H: u32 = 16;
const RUNS: u32 = 8;
const MAX_N: i32 = 4;
pub(super) const ESTIMATORS: [(&str, &str); 3] =
    [("balance", "balance"), ("power:2", "power-2"), ("pt", "pt")];

fn field(f: impl Fn(f32, f32) -> [f32; 3]) -> Image {
    let mut img = Image::new(W, H);
    for y in 0..H {
        for x in 0..W {
            img.data[(y * W + x) as usize] = f(x as f32 / W as f32, y as f32 / H as f32);
        }
    }
    img
}

fn put(dir: &Path, rel: &str, img: &Image) {
    let p = dir.join(rel);
    fs::create_dir_all(p.parent().unwrap()).unwrap();
    write_exr(&p, img).unwrap();
}

/// The strategies C[i,j] of paths with n = 2..=MAX_N vertices, without the
/// lens hits C[n−1,−1] (a pinhole camera cannot be hit).
fn strategies() -> Vec<(i32, i32, i32)> {
    let mut v = Vec::new();
    for n in 2..=MAX_N {
        for i in -1..=n - 2 {
            v.push((i, n - 2 - i, n));
        }
    }
    v
}

/// Writes a complete synthetic store into `dir` (with check.json when
/// `check`); returns its summary.
pub(super) fn synthetic(dir: &Path, check: bool) -> Summary {
    let reference = |x: f32, y: f32| {
        0.05 + 0.6 * x
            + if (x - 0.5).abs() < 0.1 && y < 0.2 {
                5.0
            } else {
                0.0
            }
    };
    put(
        dir,
        "reference/mean.exr",
        &field(|x, y| {
            [
                reference(x, y),
                0.8 * reference(x, y),
                0.5 * reference(x, y),
            ]
        }),
    );
    put(
        dir,
        "reference/variance.exr",
        &field(|x, _| [1e-5 * (1.0 + x); 3]),
    );
    let mut rng = Sampler::new(&[7]);
    let mut estimators = Vec::new();
    for (k, (name, slug)) in ESTIMATORS.iter().enumerate() {
        let noise = 10f32.powi(k as i32) * 1e-3; // per-run variance scale
        let mut bias_px = vec![0f32; (W * H) as usize];
        for b in bias_px.iter_mut() {
            *b = (rng.next_f32() - 0.5) * noise.sqrt() * 0.3;
        }
        let at = |x: f32, y: f32| ((y * H as f32) as u32 * W + (x * W as f32) as u32) as usize;
        let e = format!("estimators/{slug}");
        let mean = field(|x, y| {
            let r = reference(x, y) + bias_px[at(x, y)];
            [r, 0.8 * r, 0.5 * r]
        });
        put(dir, &format!("{e}/mean.exr"), &mean);
        put(
            dir,
            &format!("{e}/variance.exr"),
            &field(|x, _| [noise * (0.2 + x); 3]),
        );
        put(
            dir,
            &format!("{e}/mse.exr"),
            &field(|x, _| [noise * (0.2 + x) * 1.1; 3]),
        );
        put(
            dir,
            &format!("{e}/relmse.exr"),
            &field(|x, y| [noise * (0.2 + x) / (reference(x, y).powi(2) + 0.01); 3]),
        );
        put(
            dir,
            &format!("{e}/bias.exr"),
            &field(|x, y| [bias_px[at(x, y)]; 3]),
        );
        put(
            dir,
            &format!("{e}/max_sample.exr"),
            &field(|x, y| [5.0 * reference(x, y); 3]),
        );
        let rel = noise as f64 * 3.0;
        let time = 0.1 * (k as f64 + 1.0);
        estimators.push(EstimatorSummary {
            name: name.to_string(),
            slug: slug.to_string(),
            image_mean: [0.4, 0.32, 0.2],
            variance_mean: noise as f64,
            mse: noise as f64,
            rel_mse: rel,
            bias: 1e-4 * k as f64,
            bias_se: 2e-4,
            time: Timing {
                median_s: time,
                min_s: time * 0.9,
                max_s: time * 1.2,
                per_run_s: vec![time; RUNS as usize],
                shared_pass: false,
            },
            efficiency: 1.0 / (rel * time),
            efficiency_mse: 1.0 / (noise as f64 * time),
            relative_efficiency: 0.0,
            rays_per_run: 1e5,
            nonfinite: 0,
            max_sample_ratio: 5.0,
            notes: if k == 2 {
                vec!["synthetic note".into()]
            } else {
                vec![]
            },
            convergence: (0..4)
                .map(|l| ConvergencePoint {
                    spp: 1 << l,
                    time_s: time * (1 << l) as f64 / 8.0,
                    mse: noise as f64 * 8.0 / (1 << l) as f64,
                    rel_mse: rel * 8.0 / (1 << l) as f64,
                    runs_mse: (0..RUNS)
                        .map(|r| noise as f64 * 8.0 / (1 << l) as f64 * (0.8 + 0.05 * r as f64))
                        .collect(),
                    runs_rel_mse: (0..RUNS)
                        .map(|r| rel * 8.0 / (1 << l) as f64 * (0.8 + 0.05 * r as f64))
                        .collect(),
                    runs_time_s: (0..RUNS)
                        .map(|r| time * (1 << l) as f64 / 8.0 * (0.9 + 0.03 * r as f64))
                        .collect(),
                })
                .collect(),
            pilot: None,
            lengths: Vec::new(),
        });
    }
    let best = estimators.iter().map(|e| e.efficiency).fold(0.0, f64::max);
    for e in &mut estimators {
        e.relative_efficiency = e.efficiency / best;
    }
    let mut strat = Vec::new();
    for (i, j, n) in strategies() {
        let name = format!("C[{i},{j}]");
        let scale = 0.5f32.powi(n - 2);
        let count = n as f32; // strategies of this length (no lens hits)
                              // Weights of one row sum to 1: a tilt by s across the image.
        let weight = move |x: f32| {
            ((1.0 + (i + 1) as f32 * x) / (count + x * (0..n).sum::<i32>() as f32)).clamp(0.0, 1.0)
        };
        let p = format!("pyramid/{name}");
        let um = field(|x, y| [scale * reference(x, y); 3]);
        put(dir, &format!("{p}/unweighted/mean.exr"), &um);
        put(
            dir,
            &format!("{p}/unweighted/variance.exr"),
            &field(|x, _| [1e-3 * (1.0 + 10.0 * x * (i + 2) as f32); 3]),
        );
        put(
            dir,
            &format!("{p}/weighted/mean.exr"),
            &field(|x, y| [scale * reference(x, y) * weight(x); 3]),
        );
        put(
            dir,
            &format!("{p}/weighted/variance.exr"),
            &field(|x, _| [1e-4 * (1.0 + x); 3]),
        );
        put(
            dir,
            &format!("{p}/weight.exr"),
            &field(|x, _| [weight(x); 3]),
        );
        strat.push(StrategySummary {
            name,
            i,
            j,
            s: i + 1,
            t: j + 1,
            n,
            unweighted_mean: [scale as f64 * 0.4; 3],
            weighted_mean: [scale as f64 * 0.4 / count as f64; 3],
            unweighted_variance_mean: 1e-3 * (i + 2) as f64,
            weighted_variance_mean: 1e-4 * (i + 2) as f64,
        });
    }
    let summary = Summary {
        schema_version: mislab::experiment::results::SCHEMA_VERSION,
        mislab_version: "0.1.0".into(),
        transport_version: mislab::transport::TRANSPORT_VERSION.into(),
        experiment: dir.file_name().unwrap().to_string_lossy().into_owned(),
        scene: "cornell".into(),
        scene_id: "builtin:cornell".into(),
        scene_facts: mislab::scene::SceneFacts {
            has_delta: false,
            analytic: None,
            delta_lights: false,
        },
        width: W,
        height: H,
        max_vertices: MAX_N as u32,
        spp: 8,
        runs: RUNS,
        seed: 1,
        epsilon: 0.01,
        pinhole: true,
        reference: ReferenceInfo {
            estimator: "balance".into(),
            spp: 1024,
            batches: 16,
            key: "0123abcd".into(),
            source: "rendered".into(),
            mean: [0.4, 0.32, 0.2],
        },
        estimators,
        pyramid: Some(PyramidSummary {
            estimator: "balance".into(),
            strategies: strat,
            oracle: false,
            pass_per_run_s: vec![0.5; RUNS as usize],
            decomposition: Vec::new(),
        }),
        timings_note: "synthetic".into(),
        path_classes: Vec::new(),
        optimum: None,
    };
    fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    fs::write(dir.join("spec.json"), r#"{"name": "synthetic", "scene": "cornell", "estimators": ["balance", "power:2", "pt"], "spp": 8, "pyramid": true}"#).unwrap();
    if check {
        // Box–Muller normals; "pt" deliberately shifted by 0.5 and widened.
        let mut z = |shift: f64, sd: f64| -> Vec<f64> {
            (0..W * H)
                .map(|_| {
                    let (u, v) = (rng.next_f32().max(1e-7) as f64, rng.next_f32() as f64);
                    shift + sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
                })
                .collect()
        };
        let check = serde_json::json!({
            "experiment": "synthetic", "scene": "cornell", "groups": [], "tails": [], "notes": [], "z_layout": "blocks",
            "pass": false, "alpha": 0.01, "block": 4, "max_rel_se": 0.03,
            "rows": [
                {"subject": "balance", "test": "1 reference", "scope": "image", "status": "pass", "p_value": 0.5, "worst": "image, R", "statistic": 0.7, "units": 3},
                {"subject": "pt", "test": "1 reference", "scope": "4x4", "status": "fail", "p_value": 1e-5, "worst": "(2,2) 4x4, G", "statistic": 5.1, "units": 42}
            ],
            "left_out": [
                {"test": "1 reference", "scope": "4x4", "subject": "pt", "left_out": 30, "tested": 42},
                {"test": "1 reference", "scope": "4x4", "subject": "balance", "left_out": 3, "tested": 69}
            ],
            "guard_blocks": {"pt": [[0, 0, 4, 4], [4, 0, 4, 4]]},
            "z_scores": { "balance": z(0.0, 1.0), "power:2": z(0.0, 1.0)[..12].to_vec(), "pt": z(0.5, 1.5) }
        });
        fs::write(dir.join("check.json"), check.to_string()).unwrap();
    }
    summary
}
