//! BDPT benchmarks: one pixel sample of the Cornell box with every
//! strategy weighted by the balance heuristic (both walks, all
//! connections, their MIS weights), and a whole small render of it.
//! Run with `cargo bench --bench bdpt`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mislab::math::Rgb;
use mislab::rng::Sampler;
use mislab::scene::builtin::builtin;
use mislab::transport::bdpt::{sample_pixel, Plan, Scratch, Sink};
use mislab::transport::{render, Estimator, RenderSettings, Strategy};
use std::hint::black_box;

/// Maximum number of path vertices of the benchmarks.
const MAX_VERTICES: u32 = 11;
/// Pixel samples per timed iteration (successive pixels of the image).
const SAMPLES: u32 = 256;

/// Sums the weighted contributions, so that nothing is optimized away.
#[derive(Default)]
struct SumSink {
    sum: Rgb,
}

impl Sink for SumSink {
    fn add(&mut self, _st: Strategy, _splat: Option<u32>, value: Rgb, weight: f64) {
        self.sum += value * weight as f32;
    }
}

fn bench(c: &mut Criterion) {
    let scene = builtin("cornell").expect("built-in scene");
    let est = Estimator::parse("balance").expect("estimator");
    let plan = Plan::new(&scene, &est, MAX_VERTICES, false);
    let (w, h) = (scene.camera.width, scene.camera.height);

    let mut g = c.benchmark_group("bdpt_cornell");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("sample_pixel_balance", |b| {
        let mut scratch = Scratch::default();
        let mut pass = 0u64;
        b.iter(|| {
            pass += 1;
            let mut sink = SumSink::default();
            let mut rays = 0;
            for k in 0..SAMPLES {
                let pixel = (k * 97) % (w * h);
                let mut sampler = Sampler::new(&[7, pass, pixel as u64]);
                rays += sample_pixel(
                    &plan,
                    &mut sampler,
                    pixel % w,
                    pixel / w,
                    &mut scratch,
                    &mut sink,
                );
            }
            black_box((rays, sink.sum))
        })
    });
    g.finish();

    let mut small = builtin("cornell").expect("built-in scene");
    small.camera = small.camera.with_resolution(64, 64);
    let settings = RenderSettings::new(1, MAX_VERTICES, 3);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group("render_cornell_64x64_1spp");
    g.sample_size(10);
    g.throughput(Throughput::Elements(64 * 64));
    g.bench_function("balance_1_thread", |b| {
        b.iter(|| pool.install(|| black_box(render(&small, &est, &settings, &|_| {}).rays)))
    });
    g.finish();
}

// No plots: criterion's plotters backend panics (FontUnavailable) once
// plotters' `ab_glyph` feature is in the build (see DEPENDENCIES.md).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
