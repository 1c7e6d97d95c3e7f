//! The command line on bad inputs and corrupt stores (issue 13, "Also
//! found"): the reference cache follows `--out` (or `MISLAB_CACHE`) and is
//! checked before rendering; `compare` refuses images of another aspect
//! ratio; `render --threads 100000` and `--max-vertices 4294967295` are
//! usage errors; a closed pipe ends `show` quietly; `show`, `plot` and
//! `check` on a corrupt store end with an error naming the file, never a
//! panic; a pbrt reflectance outside [0, 1] is clamped with a warning.
//! Each test runs the built binary and fails on the code before these
//! fixes (noted per test).

use crate::common::store::fresh_dir;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mislab"))
}

fn tmp(name: &str) -> PathBuf {
    fresh_dir("storecli", name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const SPEC: &str = r#"{"name":"t","scene":"furnace","resolution":[8,6],"max_vertices":3,
    "estimators":["pt","balance"],"pyramid":true,"spp":2,"runs":3,
    "reference":{"estimator":"balance","spp":4,"batches":2},"seed":2}"#;

/// `mislab run SPEC --out OUT --quiet --no-plots` from `cwd`.
fn run_in(cwd: &Path, spec: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.current_dir(cwd)
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out);
    c.args(["--quiet", "--no-plots"]).env_remove("MISLAB_CACHE");
    c
}

/// Before: the cache was `./results/references` whatever `--out` said, so
/// a run from a folder where that cannot be written rendered the whole
/// reference and only then failed. Now it is `references/` beside the
/// results folder (or `$MISLAB_CACHE`), and an unwritable cache is an
/// error before anything is rendered.
#[test]
fn the_reference_cache_follows_the_output_and_is_checked_first() {
    let d = tmp("cache");
    let spec = d.join("s.json");
    std::fs::write(&spec, SPEC).unwrap();
    // a working directory where ./results cannot be a folder
    let cwd = d.join("cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    std::fs::write(cwd.join("results"), "a file").unwrap();
    let out = d.join("elsewhere/r");
    let o = run_in(&cwd, &spec, &out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("elsewhere/references").is_dir());
    assert!(cwd.join("results").is_file());
    // MISLAB_CACHE under a regular file: refused before rendering
    let o = run_in(&cwd, &spec, &d.join("x"))
        .env("MISLAB_CACHE", cwd.join("results/refs"))
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("reference cache") && e.contains("results/refs") && e.contains("MISLAB_CACHE"),
        "{e}"
    );
    assert!(!d.join("x.partial").exists(), "nothing started");
    let _ = std::fs::remove_dir_all(&d);
}

fn constant(w: u32, h: u32, v: f32) -> mislab::image::Image {
    let mut img = mislab::image::Image::new(w, h);
    img.data.fill([v; 3]);
    img
}

/// Before: 32×32 against 32×16 was box-downsampled 1×2 without a word.
/// Now it is refused, saying why; 32×32 against 16×16 still compares.
#[test]
fn compare_refuses_another_aspect_ratio() {
    let d = tmp("compare");
    let (a, b, c) = (d.join("a.exr"), d.join("b.exr"), d.join("c.exr"));
    mislab::image::write_exr(&a, &constant(32, 32, 0.5)).unwrap();
    mislab::image::write_exr(&b, &constant(32, 16, 0.5)).unwrap();
    mislab::image::write_exr(&c, &constant(16, 16, 0.5)).unwrap();
    let o = bin().arg("compare").arg(&a).arg(&b).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("32x32 and 32x16") && e.contains("same integer ratio on both axes"),
        "{e}"
    );
    let o = bin().arg("compare").arg(&a).arg(&c).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: `render --threads 100000` panicked and `render --max-vertices
/// 4294967295` hung. Both are usage errors (exit 2) before rendering.
#[test]
fn render_limits_are_usage_errors() {
    let d = tmp("limits");
    let out = d.join("x.exr");
    for (flag, value, want) in [
        ("--threads", "100000", "--threads 100000"),
        ("--max-vertices", "4294967295", "--max-vertices 4294967295"),
    ] {
        let o = bin()
            .args([
                "render",
                "--scene",
                "furnace",
                "--resolution",
                "1x1",
                "--spp",
                "1",
            ])
            .args([flag, value, "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag}: {e}");
        assert!(
            e.starts_with("error: ") && e.contains(want) && !e.contains("panicked"),
            "{e}"
        );
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A finished store of [`SPEC`] in `d/name`.
fn store(d: &Path, name: &str) -> PathBuf {
    let spec = d.join("s.json");
    std::fs::write(&spec, SPEC).unwrap();
    let out = d.join(name);
    let o = run_in(d, &spec, &out)
        .env("MISLAB_CACHE", d.join("refs"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

/// Before: `mislab show X | head -1` panicked with "failed printing to
/// stdout: Broken pipe" (exit 101). Now the shell pipeline prints one
/// line and nothing on stderr.
#[test]
fn a_closed_pipe_ends_show_quietly() {
    let d = tmp("pipe");
    let out = store(&d, "r");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{}' show '{}' | head -1; echo \"status ${{PIPESTATUS:-0}}\"",
            env!("CARGO_BIN_EXE_mislab"),
            out.display()
        ))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: several corruptions of a store made `plot` or `check` panic
/// or abort. Now `show`, `plot` and `check` each either work or end with
/// an `error:` line that names the damaged file, exit 3, never a panic.
#[test]
fn show_plot_and_check_on_corrupt_stores_name_the_file() {
    let d = tmp("corrupt");
    let good = store(&d, "good");
    let copy = |name: &str| {
        let to = d.join(name);
        let o = Command::new("cp")
            .arg("-r")
            .arg(&good)
            .arg(&to)
            .output()
            .unwrap();
        assert!(o.status.success());
        to
    };
    let truncate = |p: &Path| {
        let b = std::fs::read(p).unwrap();
        std::fs::write(p, &b[..b.len() / 2]).unwrap();
    };
    let small = d.join("small.exr");
    mislab::image::write_exr(&small, &constant(4, 4, 1.0)).unwrap();
    type Damage = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, &str, Damage, bool)> = vec![
        (
            "summary truncated",
            "summary.json",
            Box::new(move |s| truncate(&s.join("summary.json"))),
            true,
        ),
        (
            "summary garbage",
            "summary.json",
            Box::new(|s| std::fs::write(s.join("summary.json"), [0xff, 0, 7]).unwrap()),
            true,
        ),
        (
            "mean missing",
            "estimators/pt/mean.exr",
            Box::new(|s| std::fs::remove_file(s.join("estimators/pt/mean.exr")).unwrap()),
            false,
        ),
        (
            "reference missing",
            "reference/mean.exr",
            Box::new(|s| std::fs::remove_file(s.join("reference/mean.exr")).unwrap()),
            false,
        ),
        (
            "mean of the wrong size",
            "estimators/pt/mean.exr",
            Box::new(move |s| {
                std::fs::copy(&small, s.join("estimators/pt/mean.exr")).unwrap();
            }),
            false,
        ),
        (
            "variance truncated",
            "estimators/balance/variance.exr",
            Box::new(move |s| truncate(&s.join("estimators/balance/variance.exr"))),
            false,
        ),
        (
            "pyramid image garbage",
            "weight.exr",
            Box::new(|s| {
                let p = std::fs::read_dir(s.join("pyramid"))
                    .unwrap()
                    .next()
                    .unwrap()
                    .unwrap()
                    .path();
                std::fs::write(p.join("weight.exr"), b"not an exr").unwrap();
            }),
            false,
        ),
        (
            "check.json garbage",
            "check.json",
            Box::new(|s| std::fs::write(s.join("check.json"), "{\"pass\": tru").unwrap()),
            false,
        ),
        (
            "spec.json missing",
            "spec.json",
            Box::new(|s| std::fs::remove_file(s.join("spec.json")).unwrap()),
            false,
        ),
    ];
    for (k, (what, file, damage, show_fails)) in cases.into_iter().enumerate() {
        let s = copy(&format!("c{k}"));
        damage(&s);
        for cmd in ["show", "plot", "check"] {
            let o = bin().arg(cmd).arg(&s).output().unwrap();
            let e = stderr(&o);
            assert!(
                !e.contains("panicked") && o.status.code().is_some(),
                "{what}, {cmd}: {e}"
            );
            match o.status.code() {
                Some(0) => assert!(cmd != "show" || !show_fails, "{what}: show must fail"),
                Some(1) => assert_eq!(cmd, "check", "{what}: {e}"),
                Some(3) => assert!(
                    e.starts_with("error: ") && e.contains(file),
                    "{what}, {cmd}: the error names {file}: {e}"
                ),
                c => panic!("{what}, {cmd}: exit {c:?}: {e}"),
            }
            if cmd == "show" && show_fails {
                assert_eq!(o.status.code(), Some(3), "{what}: {e}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: `"rgb reflectance" [5 -1 0.05]` of a diffuse material was
/// used as it was (an albedo of 5 creates energy). Now it is clamped to
/// [0, 1] as pbrt-v4 does, with a warning naming the file and line.
#[test]
fn a_pbrt_reflectance_outside_0_1_is_clamped_with_a_warning() {
    let d = tmp("albedo");
    let scene = d.join("bright.pbrt");
    std::fs::write(
        &scene,
        "Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
         Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n\
         Material \"diffuse\"\n  \"rgb reflectance\" [ 5 -1 0.05 ]\n\
         Shape \"trianglemesh\" \"point3 P\" [ -1 -1 5  1 -1 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ]\n\
         Shape \"trianglemesh\" \"point3 P\" [ 0 0 -1  1 0 -1  0 1 -1 ] \"integer indices\" [ 0 1 2 ]\n\
         AttributeEnd\n",
    )
    .unwrap();
    let s = mislab::scene::pbrt::load(&scene).unwrap();
    let w: Vec<&String> = s
        .warnings
        .iter()
        .filter(|w| w.contains("clamped"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", s.warnings);
    assert!(
        w[0].contains("bright.pbrt:5:")
            && w[0].contains("[5 -1 0.05]")
            && w[0].contains("[1 0 0.05]"),
        "{}",
        w[0]
    );
    let o = bin()
        .args(["render", "--scene"])
        .arg(&scene)
        .args(["--spp", "1", "--out"])
        .arg(d.join("x.exr"))
        .output()
        .unwrap();
    assert!(
        o.status.success() && stderr(&o).contains("clamped"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The "Store layout" section of results/README.md names every file of a
/// fresh store (with its charts and check) and the current schema version.
#[test]
fn the_documented_store_layout_lists_every_file() {
    let d = tmp("layout");
    let out = store(&d, "r");
    for cmd in ["plot", "check"] {
        let o = bin().arg(cmd).arg(&out).output().unwrap();
        assert!(
            o.status.code().is_some_and(|c| c <= 1),
            "{cmd}: {}",
            stderr(&o)
        );
    }
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/results/README.md")).unwrap();
    let start = readme
        .find("## Store layout")
        .expect("a Store layout section");
    let section = &readme[start..][..readme[start..]
        .find("\n## Shards")
        .unwrap_or(readme.len() - start)];
    let version = mislab::experiment::results::SCHEMA_VERSION;
    assert!(section.starts_with(&format!("## Store layout (`schema_version` {version})")));
    fn walk(d: &Path, base: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, base, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    let mut files = Vec::new();
    walk(&out, &out, &mut files);
    assert!(files.len() > 20, "{files:?}");
    for f in files {
        let parts: Vec<&str> = f.split('/').collect();
        let pattern = match parts.as_slice() {
            ["estimators", _, rest @ ..] => format!("estimators/<slug>/{}", rest.join("/")),
            ["pyramid", _, rest @ ..] => format!("pyramid/<C[i,j]>/{}", rest.join("/")),
            ["plots", name] => format!("plots/*.{}", name.rsplit('.').next().unwrap()),
            _ => f.clone(),
        };
        assert!(
            section.contains(&format!("`{pattern}`")),
            "{f} ({pattern}) is not in results/README.md"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in summary.as_object().unwrap().keys() {
        assert!(
            section.contains(&format!("`{key}`")),
            "summary.json's {key} is not documented"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
