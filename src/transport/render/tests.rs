//! The render loops' tests: determinism, snapshots, per-length images, and
//! the tile-major loop against the pass-major one.

use super::*;
use crate::lpe::PathClasses;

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

/// The per-length images (`RenderSettings::lengths`) are the image
/// split by path length: their sum is the image to the last rounding,
/// for a heuristic, an estimator without the pyramid's strategies and
/// a pilot-based one (per-channel weights), bit-identical at 1 and 2
/// threads.
#[test]
fn length_images_sum_to_the_image_at_any_thread_count() {
    for est in ["balance", "pt", "optimal"] {
        let mut scene = crate::scene::builtin::furnace_with(0.5, 1.0, 0.2).unwrap();
        scene.camera = scene.camera.with_resolution(9, 7);
        let mut st = RenderSettings::new(3, 5, 11);
        st.lengths = true;
        st.pilot_spp = 2;
        let e = Estimator::parse(est).unwrap();
        let at = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| render(&scene, &e, &st, &|_| {}))
        };
        let (a, b) = (at(1), at(2));
        assert_eq!(a.lengths.len(), 4, "{est}");
        assert_eq!(a.lengths, b.lengths, "{est}");
        for (k, px) in a.image.data.iter().enumerate() {
            for c in 0..3 {
                let sum: f64 = a.lengths.iter().map(|l| l.data[k][c] as f64).sum();
                let x = px[c] as f64;
                assert!(
                    (sum - x).abs() <= 1e-5 * x.abs().max(1e-3),
                    "{est}: {sum} vs {x}"
                );
            }
        }
        assert!(
            a.lengths.iter().all(|l| l.data.iter().any(|p| p[0] > 0.0)),
            "{est}"
        );
    }
}

#[test]
fn pyramid_index_matches_order() {
    for (k, st) in pyramid_strategies(7).into_iter().enumerate() {
        assert_eq!(st.index(), k);
    }
}

/// The tile-major loop against the pass-major one, at 1 and 2 threads:
/// the same bits for the image, every strategy, the oracle, the
/// snapshots, the per-length and per-class images and the in-pass
/// covariance, with the splatted C[i,0] and, with a lens, C[i,−1].
#[test]
fn tile_major_has_the_bits_of_the_pass_major_loop() {
    // The mirror spheres and the small bright light spread the
    // contributions over enough binades for the f64 sums to round, so
    // that an addition out of order shows (not so in the furnace).
    let mut scene = crate::scene::builtin::builtin("smallvcm-mirror").unwrap();
    scene.camera = scene.camera.with_resolution(40, 24);
    scene.camera.lens_radius = 0.2;
    let mut st = RenderSettings::new(6, 8, 5);
    st.snapshots = vec![2, 1, 7];
    st.pyramid = true;
    st.oracle = true;
    st.lengths = true;
    st.covariance = true;
    let exprs = ["L D E".to_string(), "L S+ .* E".to_string()];
    st.classes = Some(std::sync::Arc::new(PathClasses::compile(&exprs).unwrap()));
    let est = Estimator::parse("balance").unwrap();
    let at = |threads, l| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| render_with(&scene, &est, &st, &|_| {}, Some(l)))
    };
    let a = at(2, Loop::PassMajor);
    let snaps = |o: &RenderOutput| -> Vec<(u32, Image)> {
        o.snapshots.iter().map(|s| (s.0, s.1.clone())).collect()
    };
    for threads in [1, 2] {
        let b = at(threads, Loop::TileMajor);
        assert_eq!(a.image, b.image, "{threads}");
        assert_eq!((a.rays, a.nonfinite), (b.rays, b.nonfinite));
        assert_eq!(a.pyramid, b.pyramid);
        assert_eq!(a.oracle, b.oracle);
        assert_eq!(snaps(&a), snaps(&b));
        assert_eq!(a.lengths, b.lengths);
        assert_eq!(a.classes, b.classes);
        assert_eq!(a.covariance, b.covariance);
    }
    assert_eq!(a.snapshots.len(), 2);
    assert_eq!(
        (a.lengths.len(), a.classes.len(), a.covariance.len()),
        (7, 3, 7)
    );
    // Not vacuous: splats of both kinds and oracle terms arrived, and
    // every film has both eye-side and splatted values.
    let nonzero = |img: &Image| img.data.iter().any(|p| p[0] != 0.0);
    let any = |j: &str| {
        (a.pyramid.iter().zip(&a.oracle))
            .filter(|(p, _)| p.0.ends_with(j))
            .any(|(p, m2)| nonzero(&p.1) && nonzero(m2))
    };
    assert!(any(",-1]") && any(",0]") && any(",1]"));
    assert!(a.classes.iter().all(nonzero) && a.lengths.iter().all(nonzero));
    assert!(a.covariance.iter().filter(|c| nonzero(c)).count() >= 3);
    let mut plain = RenderSettings::new(6, 8, 5);
    plain.snapshots = st.snapshots.clone();
    assert_eq!(render(&scene, &est, &plain, &|_| {}).image, a.image);
}

/// The same with the environment light (x_0 at infinity, C[0,j] by
/// `env::connect_env`, eye walks escaping to it): tile-major at 2
/// threads against pass-major, pyramid and oracle.
#[test]
fn tile_major_has_the_bits_of_the_pass_major_loop_with_an_environment() {
    let mut scene = crate::scene::builtin::builtin("env-furnace").unwrap();
    scene.camera = scene.camera.with_resolution(12, 9);
    let mut st = RenderSettings::new(3, 5, 8);
    st.pyramid = true;
    st.oracle = true;
    st.covariance = true;
    let est = Estimator::parse("power:2").unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let at = |l| pool.install(|| render_with(&scene, &est, &st, &|_| {}, Some(l)));
    let (a, b) = (at(Loop::PassMajor), at(Loop::TileMajor));
    assert_eq!(a.image, b.image);
    assert_eq!(a.pyramid, b.pyramid);
    assert_eq!(a.oracle, b.oracle);
    assert_eq!(a.covariance, b.covariance);
    assert_eq!(a.rays, b.rays);
    assert!(a.image.data.iter().any(|p| p[0] > 0.0));
    let splatted = a.pyramid.iter().filter(|p| p.0.ends_with(",0]"));
    assert!(splatted
        .into_iter()
        .any(|p| p.2.data.iter().any(|x| x[0] > 0.0)));
}
