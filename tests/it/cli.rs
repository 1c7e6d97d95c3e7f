//! The command line as scripts see it (README "Exit codes and JSON
//! output"): the exit code of each kind of outcome, `--json` output that
//! parses with the documented fields, shell completions, loader warnings
//! on stderr only, a closed stdout pipe, and `compare`'s metrics on images
//! whose metrics are known in closed form. Each test runs the built
//! binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mislab::image::{write_exr, Image};
use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mislab"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-clitest-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The exit code, with both streams in the message when it differs.
fn assert_code(out: &Output, code: i32, what: &str) {
    assert_eq!(
        out.status.code(),
        Some(code),
        "{what}\nstdout:\n{}\nstderr:\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

fn json_of(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON document ({e}):\n{}",
            text(&out.stdout)
        )
    })
}

fn constant(w: u32, h: u32, v: [f32; 3]) -> Image {
    let mut img = Image::new(w, h);
    img.data.fill(v);
    img
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn usage_errors_exit_with_2() {
    let d = tmp("usage");
    let out = p(&d.join("x.exr")).to_string();
    for args in [
        vec!["frobnicate"],
        vec!["render", "--scene", "cornell"],
        vec!["render", "--scene", "no-such-scene", "--out", &out],
        vec![
            "render",
            "--scene",
            "cornell",
            "--estimator",
            "C[x]",
            "--out",
            &out,
        ],
        vec!["render", "--scene", "cornell", "--spp", "0", "--out", &out],
        vec!["render", "--scene", "cornell", "--out", "x.png"],
        vec!["check", "--alpha", "2", "results/none"],
        vec!["compare", "a.exr", "b.exr", "--epsilon", "0"],
        vec!["completions", "tcsh"],
        vec!["bench", "--estimators", "nonsense", "--threads", "1"],
    ] {
        assert_code(&run(&args), 2, &args.join(" "));
    }
    assert!(!d.join("x.exr").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn input_errors_exit_with_3() {
    let d = tmp("input");
    let a = d.join("a.exr");
    write_exr(&a, &constant(4, 4, [1.0; 3])).unwrap();
    std::fs::write(d.join("bad.exr"), b"not an exr").unwrap();
    let missing = d.join("missing");
    for args in [
        vec!["show", p(&missing)],
        vec!["check", p(&missing)],
        vec!["compare", p(&a), p(&d.join("none.exr"))],
        vec!["compare", p(&a), p(&d.join("bad.exr"))],
        vec![
            "render",
            "--scene",
            p(&d.join("none.pbrt")),
            "--out",
            p(&d.join("o.exr")),
        ],
    ] {
        let out = run(&args);
        assert_code(&out, 3, &args.join(" "));
        assert!(
            text(&out.stderr).starts_with("error: "),
            "{}",
            text(&out.stderr)
        );
        assert!(out.stdout.is_empty());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn list_json_names_every_scene_and_estimator_form() {
    let out = run(&["list", "--json"]);
    assert_code(&out, 0, "list --json");
    let j = json_of(&out);
    let names: Vec<&str> = j["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    let expected: Vec<&str> = mislab::scene::builtin::BUILTIN_SCENES
        .iter()
        .map(|s| s.0)
        .collect();
    assert_eq!(names, expected);
    let forms = j["estimators"].as_array().unwrap();
    assert!(forms.iter().any(|f| f["form"] == "pt"));
    assert!(forms.iter().all(|f| f["description"].is_string()));
}

#[test]
fn completions_for_bash_zsh_and_fish() {
    for shell in ["bash", "zsh", "fish"] {
        let out = run(&["completions", shell]);
        assert_code(&out, 0, shell);
        let s = text(&out.stdout);
        for word in ["mislab", "render", "compare", "estimator", "json"] {
            assert!(s.contains(word), "{shell} completion lacks {word}");
        }
    }
}

/// `mislab completions bash | <reader that has exited>`: the write fails
/// with EPIPE; the process must end by SIGPIPE, quietly, not panic in
/// `println!` (which exits 101 with "failed printing to stdout").
#[cfg(unix)]
#[test]
fn a_closed_stdout_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    for args in [&["completions", "bash"][..], &["list", "--json"][..]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader); // every write to `writer` now fails with EPIPE
        let out = bin()
            .args(args)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{err}"
        );
        assert_eq!(out.status.signal(), Some(13), "{:?}: SIGPIPE", out.status);
    }
}

/// A minimal pbrt-v4 scene with a directive the loader ignores with a
/// warning (`PixelFilter`): the warning goes to stderr, never stdout.
#[test]
fn loader_warnings_go_to_stderr() {
    let d = tmp("warn");
    let scene = d.join("scene.pbrt");
    std::fs::write(
        &scene,
        "PixelFilter \"gaussian\"\n\
         Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
         Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ]\n\
         Shape \"trianglemesh\" \"point3 P\" [ -1 -1 5  1 -1 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\n\
         AttributeEnd\n",
    )
    .unwrap();
    let out = run(&[
        "render",
        "--scene",
        p(&scene),
        "--spp",
        "1",
        "--threads",
        "1",
        "--out",
        p(&d.join("o.exr")),
    ]);
    assert_code(&out, 0, "render");
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert!(se.contains("warning") && se.contains("PixelFilter"), "{se}");
    assert!(
        !so.contains("warning") && !so.contains("PixelFilter"),
        "{so}"
    );
    assert!(so.contains("mean"), "the summary stays on stdout: {so}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Constant images: MSE, relMSE and MAE in closed form; FLIP of an image
/// against itself is 0; the difference EXR and the error-map PNG are
/// written.
#[test]
fn compare_metrics_on_known_images() {
    let d = tmp("metrics");
    let (a, b) = (d.join("a.exr"), d.join("b.exr"));
    write_exr(&a, &constant(16, 16, [0.75, 0.5, 0.25])).unwrap();
    // B at half the resolution: compared after box-downsampling A
    write_exr(&b, &constant(8, 8, [0.5, 0.5, 0.5])).unwrap();
    let (diff, map) = (d.join("diff.exr"), d.join("flip.png"));
    let out = run(&[
        "compare",
        p(&a),
        p(&b),
        "--json",
        "--epsilon",
        "0.25",
        "--diff",
        p(&diff),
        "--error-map",
        p(&map),
    ]);
    assert_code(&out, 0, "compare");
    let j = json_of(&out);
    let m = &j["metrics"];
    let close = |v: &Value, x: f64| (v.as_f64().unwrap() - x).abs() < 1e-12;
    // channel differences 0.25, 0, -0.25
    assert!(close(&m["mse"]["rgb"][0], 0.0625) && close(&m["mse"]["rgb"][1], 0.0));
    assert!(close(&m["mse"]["all"], 0.125 / 3.0), "{m}");
    assert!(close(&m["mae"]["all"], 0.5 / 3.0), "{m}");
    assert!(
        close(&m["rel_mse"]["rgb"][2], 0.0625 / (0.25 + 0.25)),
        "{m}"
    );
    assert!(close(&m["epsilon"], 0.25));
    let flip = m["flip"]["mean"].as_f64().unwrap();
    assert!(flip > 0.0 && flip < 1.0, "{m}");
    assert_eq!(j["width"], 8);
    let dimg = mislab::image::read_exr(&diff).unwrap();
    assert_eq!((dimg.width, dimg.get(3, 3)), (8, [0.25, 0.0, -0.25]));
    assert_eq!(&std::fs::read(&map).unwrap()[..4], b"\x89PNG");
    // an image against itself: all zero, FLIP included
    let same = json_of(&run(&["compare", p(&a), p(&a), "--json"]));
    for k in ["mse", "rel_mse", "mae"] {
        assert_eq!(same["metrics"][k]["all"], 0.0, "{k}");
    }
    assert_eq!(same["metrics"]["flip"]["max"], 0.0);
    // the text form names the metrics and ε
    let t = text(&run(&["compare", p(&a), p(&b)]).stdout);
    for w in ["MSE", "relMSE", "(ε = 0.01)", "MAE", "FLIP"] {
        assert!(t.contains(w), "{w}: {t}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A tiny experiment run through the binary: `show --json` is the
/// summary; `check --json` is the report, exit code 0 when it passes and
/// 1 when it fails (the failing side is in tests/it/check/'s
/// `command_exit_status_and_check_json`, which injects a bias).
#[test]
fn show_and_check_json_of_a_tiny_experiment() {
    let d = tmp("exp");
    let spec = d.join("tiny.json");
    std::fs::write(
        &spec,
        r#"{"name":"tiny","scene":"furnace","resolution":[8,8],"max_vertices":4,
            "estimators":["nee","balance"],"spp":4,"runs":3,
            "reference":{"estimator":"balance","spp":32,"batches":4},"seed":3}"#,
    )
    .unwrap();
    let dir = d.join("results");
    let out = bin()
        .args([
            "run",
            p(&spec),
            "--out",
            p(&dir),
            "-q",
            "--no-plots",
            "--threads",
            "1",
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    assert_code(&out, 0, "run");
    let show = run(&["show", p(&dir), "--json"]);
    assert_code(&show, 0, "show --json");
    let s = json_of(&show);
    assert_eq!(s["experiment"], "tiny");
    assert_eq!(s["estimators"].as_array().unwrap().len(), 2);
    assert!(s["estimators"][0]["rel_mse"].is_number());
    let check = run(&["check", p(&dir), "--json"]);
    let c = json_of(&check);
    let pass = c["pass"].as_bool().unwrap();
    assert_code(&check, if pass { 0 } else { 1 }, "check --json");
    assert!(c["rows"].as_array().is_some_and(|r| !r.is_empty()));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bench_json_has_one_measurement_per_configuration() {
    let out = run(&[
        "bench",
        "--scene",
        "furnace",
        "--resolution",
        "8x8",
        "--spp",
        "1",
        "--max-vertices",
        "3",
        "--estimators",
        "pt",
        "--threads",
        "1",
        "--json",
        "-q",
    ]);
    assert_code(&out, 0, "bench --json");
    assert!(out.stderr.is_empty(), "-q: {}", text(&out.stderr));
    let j = json_of(&out);
    let m = j["measurements"].as_array().unwrap();
    assert_eq!(m.len(), 1);
    assert_eq!(
        (m[0]["estimator"].as_str(), m[0]["threads"].as_u64()),
        (Some("pt"), Some(1))
    );
    assert_eq!(m[0]["paths"], 64);
    for k in [
        "wall_s",
        "cpu_s",
        "rss_mb",
        "paths_per_s",
        "rays_per_s",
        "paths_per_cpu_s",
    ] {
        assert!(m[0][k].is_number(), "{k}");
    }
    assert_eq!(j["load_average"].as_array().unwrap().len(), 3);
}
