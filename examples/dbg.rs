use mislab::scene::builtin::furnace_with;
use mislab::transport::{render, Estimator, RenderSettings};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lens: f32 = args[1].parse().unwrap();
    let mut s = furnace_with(0.5, 1.0, lens).unwrap();
    s.camera = s.camera.with_resolution(12, 12);
    for e in &args[2..] {
        let est = Estimator::parse(e).unwrap();
        let out = render(&s, &est, &RenderSettings::new(300, 5, 1), &|_| {});
        let m = out.image.mean();
        println!("{e}: {:.5}", (m[0] + m[1] + m[2]) / 3.0);
    }
}
