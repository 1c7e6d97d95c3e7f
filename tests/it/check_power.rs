//! The power of `mislab check`: the paired test 2 against the unpaired
//! one on the same runs, and the minimum detectable bias (MDB) with its
//! "not tested" verdict.
//!
//! One Cornell store at the default size of tests/it/check/ (64², 5
//! vertices, 16 runs × 8 spp, balance with the pyramid, seed 11), checked
//! at α = 0.01 with `CheckConfig::paired` on (per-run block means,
//! `check::paired`) and off (Welch with the Cauchy–Schwarz bound). Then
//! a scale f on one strategy, C[0,2] (a connection from the light's
//! first vertex to the eye's third), injected through the test-only
//! `Defect::ScaleStrategy`, |f − 1| ∈ {1, 2, 3, 5} %: the smallest f each
//! variant of test 2 rejects. Measured (seed 11): the paired MDB over the
//! unpaired one has median 0.71 over the 10 strategies both test (0.02
//! for C[0,0], 1.005 at worst), and C[0,2] × f is first rejected at f =
//! 1.03 paired, 1.05 unpaired; about 30 s. The false-positive rate of
//! the paired test is measured in check::false_positive_rate_is_consistent_with_alpha.

use mislab::check::{check, CheckConfig, Report, Status};
use mislab::transport::bdpt::Defect;
use mislab::transport::Strategy;

use super::check::{describe_failures, run_store, spec, tmp, DEFAULT};

/// Per strategy, its smallest detectable bias through test 2.
fn test2_mdb(r: &Report) -> Vec<(String, Option<f64>)> {
    r.detectable
        .iter()
        .filter(|d| d.kind == "strategy")
        .map(|d| (d.name.clone(), d.mdb.filter(|_| d.via.starts_with('2'))))
        .collect()
}

fn test2_fails(r: &Report) -> bool {
    r.rows
        .iter()
        .any(|x| x.test == "2 strategies" && x.status == Status::Fail)
}

#[test]
fn paired_test_2_is_more_powerful_on_the_same_runs() {
    let root = tmp("paired");
    let cornell = spec("paired", "cornell", DEFAULT, &["balance"], 11, "");
    let unpaired_cfg = CheckConfig {
        paired: false,
        ..Default::default()
    };
    let (_, input) = run_store(&cornell, Defect::None, &root);
    assert!(input.run_blocks.is_some(), "the store has no run blocks");
    let paired = check(&input, &CheckConfig::default());
    let unpaired = check(&input, &unpaired_cfg);
    println!("paired:   {}", paired.headline);
    println!("unpaired: {}", unpaired.headline);
    assert!(paired.pass, "{}", describe_failures(&paired));
    assert!(unpaired.pass, "{}", describe_failures(&unpaired));
    let mut ratios = Vec::new();
    for ((name, p), (_, u)) in test2_mdb(&paired).iter().zip(test2_mdb(&unpaired)) {
        let fmt = |d: Option<f64>| d.map_or("-".into(), |d| format!("{:.2} %", 100.0 * d));
        println!("{name}: test 2 MDB paired {} unpaired {}", fmt(*p), fmt(u));
        if let (Some(p), Some(u)) = (p, u) {
            ratios.push(p / u);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    println!(
        "MDB ratio paired/unpaired over {} strategies: median {median:.3}, range [{:.3}, {:.3}]",
        ratios.len(),
        ratios[0],
        ratios[ratios.len() - 1]
    );
    assert!(
        median < 1.0,
        "the paired test is not more powerful: {median}"
    );

    // "not tested": a threshold below every MDB flags every row and
    // subject, and the check still passes (nothing was detected)
    let strict = check(
        &input,
        &CheckConfig {
            max_mdb: 1e-9,
            ..Default::default()
        },
    );
    assert!(strict.pass && strict.detectable.iter().all(|d| !d.tested));
    assert!(strict
        .rows
        .iter()
        .filter(|r| r.mdb.is_some())
        .all(|r| r.status == Status::NotTested));
    assert!(
        strict.headline.contains("not tested"),
        "{}",
        strict.headline
    );

    // an injected scale of C[0,2]: the smallest f each variant rejects
    let mut first = [None, None];
    for d in [0.01, 0.02, 0.03, 0.05] {
        let f = 1.0 + d;
        let defect = Defect::ScaleStrategy {
            st: Strategy::new(0, 2),
            factor: f as f32,
        };
        let (_, input) = run_store(&cornell, defect, &root);
        for (k, cfg) in [CheckConfig::default(), unpaired_cfg.clone()]
            .iter()
            .enumerate()
        {
            let r = check(&input, cfg);
            if first[k].is_none() && test2_fails(&r) {
                first[k] = Some(f);
            }
        }
        println!(
            "C[0,2] x {f}: paired rejects {:?}, unpaired {:?}",
            first[0], first[1]
        );
        if first[1].is_some() {
            break;
        }
    }
    let [p, u] = first;
    println!("C[0,2] x f: smallest f rejected by test 2: paired {p:?}, unpaired {u:?}");
    let p = p.expect("the paired test 2 missed C[0,2] x 1.05");
    assert!(u.is_none_or(|u| p <= u), "paired {p} after unpaired {u:?}");
    std::fs::remove_dir_all(&root).ok();
}
