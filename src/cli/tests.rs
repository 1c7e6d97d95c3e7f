//! Tests of the command line that need no renderer: argument parsing, the
//! scene resolver's errors, the listing, and output writing from a
//! synthetic `RenderOutput`.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Parser;
use mislab::image::{read_exr, Image};
use mislab::scene::builtin::BUILTIN_SCENES;
use mislab::scene::{resolve, SceneSource};
use mislab::transport::{RenderOutput, RenderSettings};

use super::list::lines;
use super::render::{
    output_lines, parse_resolution, write_outputs, OutputPaths, RenderArgs, Resolution,
};
use crate::{Cli, Command};
use mislab::transport::estimator::ESTIMATOR_FORMS;

fn render_args(argv: &[&str]) -> Result<RenderArgs, clap::Error> {
    let full: Vec<&str> = ["mislab", "render"].iter().chain(argv).copied().collect();
    match Cli::try_parse_from(full)?.command {
        Command::Render(a) => Ok(a),
        _ => unreachable!("only render is parsed here"),
    }
}

fn scratch_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-cli-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn resolution_parser() {
    assert_eq!(
        parse_resolution("512x384"),
        Ok(Resolution {
            width: 512,
            height: 384
        })
    );
    assert_eq!(
        parse_resolution(" 64X32 "),
        Ok(Resolution {
            width: 64,
            height: 32
        })
    );
    assert_eq!(
        parse_resolution("7×5"),
        Ok(Resolution {
            width: 7,
            height: 5
        })
    );
    for bad in [
        "", "512", "512x", "x512", "0x10", "10x0", "-4x4", "4.5x4", "4x4x4", "axb", "512 384",
    ] {
        let e = parse_resolution(bad).unwrap_err();
        assert!(e.contains("WIDTHxHEIGHT"), "{bad}: {e}");
    }
    assert!(parse_resolution("20000x10")
        .unwrap_err()
        .contains("at most"));
}

#[test]
fn render_arguments_parse_with_defaults() {
    let a = render_args(&["--scene", "cornell", "--out", "x.exr"]).unwrap();
    assert_eq!(a.scene, "cornell");
    assert_eq!(a.estimator, "nee");
    assert_eq!(
        (a.spp, a.resolution, a.max_vertices, a.aperture, a.threads),
        (None, None, None, None, None)
    );
    assert_eq!(
        (a.seed, a.pyramid, a.quiet, a.exposure),
        (0, false, false, 0.0)
    );
    assert_eq!(a.out, PathBuf::from("x.exr"));

    let a = render_args(&[
        "--scene",
        "s.pbrt",
        "--estimator",
        "C[1,2]",
        "--spp",
        "16",
        "--resolution",
        "320x240",
        "--max-vertices",
        "7",
        "--aperture",
        "0.05",
        "--seed",
        "9",
        "--threads",
        "1",
        "--pyramid",
        "--exposure",
        "-1.5",
        "--quiet",
        "--out",
        "r/o.exr",
    ])
    .unwrap();
    assert_eq!(a.estimator, "C[1,2]");
    assert_eq!(a.spp, Some(16));
    assert_eq!(
        a.resolution,
        Some(Resolution {
            width: 320,
            height: 240
        })
    );
    assert_eq!(
        (a.max_vertices, a.aperture, a.seed, a.threads),
        (Some(7), Some(0.05), 9, Some(1))
    );
    assert!(a.pyramid && a.quiet);
    assert_eq!(a.exposure, -1.5);
}

#[test]
fn render_arguments_are_rejected_with_reasons() {
    let e = render_args(&[
        "--scene",
        "cornell",
        "--resolution",
        "640by480",
        "--out",
        "x.exr",
    ])
    .unwrap_err();
    assert!(e.to_string().contains("WIDTHxHEIGHT"), "{e}");
    let e = render_args(&["--scene", "cornell"]).unwrap_err();
    assert!(e.to_string().contains("--out"), "{e}");
    let e = render_args(&["--scene", "cornell", "--spp", "many", "--out", "x.exr"]).unwrap_err();
    assert!(e.to_string().contains("--spp"), "{e}");
    assert!(Cli::try_parse_from(["mislab", "list"]).is_ok());
    assert!(Cli::try_parse_from(["mislab", "frobnicate"]).is_err());
}

#[test]
fn output_paths() {
    let p = OutputPaths::new(Path::new("results/run/cornell.exr")).unwrap();
    assert_eq!(p.png, PathBuf::from("results/run/cornell.png"));
    assert_eq!(p.pyramid_dir, PathBuf::from("results/run/cornell.pyramid"));
    let (u, w) = p.pyramid_files("C[0,1]").unwrap();
    assert_eq!(
        u,
        PathBuf::from("results/run/cornell.pyramid/C[0,1].unweighted.exr")
    );
    assert_eq!(
        w,
        PathBuf::from("results/run/cornell.pyramid/C[0,1].weighted.exr")
    );
    assert!(p.pyramid_files("../x").is_err());
    for bad in ["out.png", "out", "dir/.exr"] {
        assert!(OutputPaths::new(Path::new(bad)).is_err(), "{bad}");
    }
    // a missing folder is created; one that cannot be (below a file) is an error
    let m = scratch_dir("mkdir");
    OutputPaths::new(&m.join("new/sub/a.exr"))
        .unwrap()
        .check_writable()
        .unwrap();
    assert!(m.join("new/sub").is_dir());
    std::fs::write(m.join("file"), b"x").unwrap();
    let e = OutputPaths::new(&m.join("file/a.exr"))
        .unwrap()
        .check_writable()
        .unwrap_err();
    assert!(e.to_string().contains("is not a directory"), "{e}");
    let d = scratch_dir("probe");
    OutputPaths::new(&d.join("a.exr"))
        .unwrap()
        .check_writable()
        .unwrap();
    assert_eq!(
        fs::read_dir(&d).unwrap().count(),
        0,
        "the probe file is removed"
    );
    fs::remove_dir_all(&d).unwrap();
}

fn synthetic(w: u32, h: u32, value: f32) -> Image {
    let mut img = Image::new(w, h);
    for (i, p) in img.data.iter_mut().enumerate() {
        *p = [value, value * 0.5, i as f32];
    }
    img
}

fn synthetic_output() -> RenderOutput {
    RenderOutput {
        image: synthetic(6, 4, 1.0),
        pyramid: vec![
            ("C[-1,1]".into(), synthetic(6, 4, 2.0), synthetic(6, 4, 0.5)),
            ("C[0,0]".into(), synthetic(6, 4, 3.0), synthetic(6, 4, 0.25)),
        ],
        oracle: Vec::new(),
        nonfinite: 3,
        notes: vec!["C[0,-1] cannot produce paths through a pinhole".into()],
        rays: 1_000_000,
        snapshots: Vec::new(),
        classes: Vec::new(),
        pilot: None,
        lengths: Vec::new(),
        covariance: Vec::new(),
    }
}

#[test]
fn writes_exr_png_and_pyramid_from_a_synthetic_render() {
    let d = scratch_dir("out");
    let paths = OutputPaths::new(&d.join("img.exr")).unwrap();
    let out = synthetic_output();
    let written = write_outputs(&paths, &out, 0.0).unwrap();
    assert_eq!(written.len(), 2 + 4);
    assert_eq!(read_exr(&paths.exr).unwrap(), out.image);
    assert_eq!(&fs::read(&paths.png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    for (name, u, w) in &out.pyramid {
        let (pu, pw) = paths.pyramid_files(name).unwrap();
        assert_eq!(&read_exr(&pu).unwrap(), u);
        assert_eq!(&read_exr(&pw).unwrap(), w);
    }
    let mut names: Vec<String> = fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["img.exr", "img.png", "img.pyramid"],
        "no temporary file left"
    );
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_nonfinite_image_writes_nothing() {
    let d = scratch_dir("nan");
    let paths = OutputPaths::new(&d.join("img.exr")).unwrap();
    let mut out = synthetic_output();
    out.pyramid[1].2.data[5][0] = f32::NAN;
    let e = format!("{:#}", write_outputs(&paths, &out, 0.0).unwrap_err());
    assert!(
        e.contains("NaN") && e.contains("C[0,0].weighted.exr"),
        "{e}"
    );
    assert_eq!(fs::read_dir(&d).unwrap().count(), 0);
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn summary_reports_rays_mean_nonfinite_and_notes() {
    let s = RenderSettings::new(4, 8, 2);
    let l = output_lines(
        "nee",
        &s,
        &synthetic_output(),
        Duration::from_millis(500),
        2,
    )
    .join("\n");
    assert!(
        l.contains("4 spp, max 8 vertices, seed 2, 2 threads"),
        "{l}"
    );
    assert!(l.contains("2.000 Mrays/s"), "{l}");
    assert!(
        l.contains("R 1.000000e0  G 5.000000e-1  B 1.150000e1"),
        "{l}"
    );
    assert!(
        l.contains("3 samples dropped") && l.contains("note       C[0,-1]"),
        "{l}"
    );
}

#[test]
fn scene_resolver_errors_name_the_choices() {
    assert_eq!(
        resolve("cornell", None).unwrap(),
        SceneSource::Builtin("cornell".into())
    );
    let e = resolve("cornel", None).unwrap_err().to_string();
    for (name, _) in BUILTIN_SCENES {
        assert!(e.contains(name), "{e}");
    }
    assert!(e.contains("did you mean 'cornell'?"), "{e}");
    let e = resolve("/no/such/scene.pbrt", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not exist"), "{e}");
    let d = scratch_dir("scene");
    let f = d.join("scene.obj");
    fs::write(&f, "").unwrap();
    assert!(resolve(f.to_str().unwrap(), None)
        .unwrap_err()
        .to_string()
        .contains("only pbrt-v4"));
    let f = d.join("scene.pbrt");
    fs::write(&f, "").unwrap();
    assert_eq!(
        resolve(f.to_str().unwrap(), None).unwrap(),
        SceneSource::Pbrt(f.clone())
    );
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn list_shows_every_scene_and_estimator_form() {
    let l = lines();
    for (name, desc) in BUILTIN_SCENES {
        assert!(
            l.iter().any(|x| x.contains(name) && x.contains(desc)),
            "{name}"
        );
    }
    for (form, _) in ESTIMATOR_FORMS {
        assert!(l.iter().any(|x| x.trim_start().starts_with(form)), "{form}");
    }
}
