//! `mislab render`: one scene, one estimator → a linear float EXR, a PNG
//! preview beside it (same stem), optionally the strategy pyramid.
//!
//! Order of work: validate every argument and the output location first
//! (so that a typo never costs a render), load the scene, apply overrides
//! (`mislab::settings`, the same limits as a spec's),
//! render on a rayon pool of `--threads` threads, check all images for
//! non-finite pixels, then write each file atomically.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mislab::image::{write_exr, write_png_preview, Image};
use mislab::scene::{self, Scene};
use mislab::settings::{thread_pool, Overrides, Source};
use mislab::transport::{render, Estimator, RenderOutput, RenderSettings};

use super::output::as_usage;

/// Arguments of `mislab render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Built-in scene name (see `mislab list`) or a pbrt-v4 scene file (*.pbrt).
    #[arg(long)]
    pub scene: String,
    /// Estimator name (see `mislab list`).
    #[arg(long, default_value = "nee")]
    pub estimator: String,
    /// Samples (passes) per pixel [default: the scene's].
    #[arg(long)]
    pub spp: Option<u32>,
    /// Image resolution WIDTHxHEIGHT, e.g. 512x512 (same field of view on the shorter axis).
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<Resolution>,
    /// Maximum number of path vertices, camera and light vertex included [default: the scene's].
    #[arg(long)]
    pub max_vertices: Option<u32>,
    /// Lens (aperture) radius in scene units; 0 is a pinhole. The focus distance is kept.
    #[arg(long)]
    pub aperture: Option<f32>,
    /// Seed of the random sequences.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write every strategy C[i,j] (unweighted and weighted) to <stem>.pyramid/.
    #[arg(long)]
    pub pyramid: bool,
    /// With --pyramid: the memory budget in MB of the pass-major loop's
    /// sums; above it the render is tile-major when that is estimated
    /// smaller (same bits, a second light walk per sample; README
    /// "Memory of the pyramid") [default: 512, or $MISLAB_PYRAMID_MEMORY].
    #[arg(long, value_name = "MB")]
    pub pyramid_memory: Option<u64>,
    /// Exposure of the PNG preview in stops (scale 2^stops).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// No progress bar and no summary (errors are still reported).
    #[arg(long, short)]
    pub quiet: bool,
    /// Output file, must end in .exr; the preview goes to the same stem with .png.
    #[arg(long)]
    pub out: PathBuf,
}

/// An image resolution in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resolution {
    pub width: u32,
    pub height: u32,
}

/// Parses `WIDTHxHEIGHT` (also `X` or `×`) with positive integers, in
/// the limits of `settings::Overrides::validate`.
pub fn parse_resolution(s: &str) -> Result<Resolution, String> {
    let bad = || {
        format!("bad resolution '{s}': expected WIDTHxHEIGHT with positive integers, e.g. 512x384")
    };
    let t = s.trim();
    let (w, h) = t.split_once(['x', 'X', '×']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Overrides {
        resolution: Some([w, h]),
        ..Default::default()
    }
    .validate(Source::Cli)
    .map_err(|e| e.to_string())?;
    Ok(Resolution {
        width: w,
        height: h,
    })
}

/// The files one render writes.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputPaths {
    pub exr: PathBuf,
    pub png: PathBuf,
    /// `<stem>.pyramid/` beside the EXR.
    pub pyramid_dir: PathBuf,
}

impl OutputPaths {
    /// Checks that `out` names an `.exr` file and derives the others.
    pub fn new(out: &Path) -> Result<OutputPaths> {
        let ext_ok = out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if !ext_ok || out.file_stem().is_none_or(|s| s.is_empty()) {
            bail!("--out {} must name a file ending in .exr", out.display());
        }
        Ok(OutputPaths {
            exr: out.to_path_buf(),
            png: out.with_extension("png"),
            pyramid_dir: out.with_extension("pyramid"),
        })
    }

    /// Paths of the unweighted and weighted image of strategy `name`.
    pub fn pyramid_files(&self, name: &str) -> Result<(PathBuf, PathBuf)> {
        if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
            bail!("strategy name '{name}' cannot be used as a file name");
        }
        Ok((
            self.pyramid_dir.join(format!("{name}.unweighted.exr")),
            self.pyramid_dir.join(format!("{name}.weighted.exr")),
        ))
    }

    /// Creates the output directory if needed and fails early, before any
    /// rendering, if it cannot be written (probed with a temporary file).
    pub fn check_writable(&self) -> Result<()> {
        let dir = match self.exr.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.exists() {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        }
        if !dir.is_dir() {
            bail!("output directory {} is not a directory", dir.display());
        }
        if self.exr.is_dir() {
            bail!("--out {} is a directory", self.exr.display());
        }
        let probe = dir.join(format!(".mislab-write-probe.{}", std::process::id()));
        fs::write(&probe, b"")
            .with_context(|| format!("output directory {} is not writable", dir.display()))?;
        let _ = fs::remove_file(&probe);
        Ok(())
    }
}

/// Writes the EXR, the PNG preview and (if non-empty) the pyramid. Every
/// image is checked for non-finite pixels before the first file is
/// written, so an invalid render writes nothing; each file is atomic.
/// Returns the paths written.
pub fn write_outputs(
    paths: &OutputPaths,
    output: &RenderOutput,
    exposure: f32,
) -> Result<Vec<PathBuf>> {
    let mut jobs: Vec<(PathBuf, &Image)> = vec![(paths.exr.clone(), &output.image)];
    for (name, unweighted, weighted) in &output.pyramid {
        let (u, w) = paths.pyramid_files(name)?;
        jobs.push((u, unweighted));
        jobs.push((w, weighted));
    }
    for (path, img) in &jobs {
        let bad = img.count_nonfinite();
        if bad > 0 {
            bail!(
                "{bad} pixels of the image for {} are NaN or infinite; nothing was written",
                path.display()
            );
        }
    }
    if !output.pyramid.is_empty() {
        fs::create_dir_all(&paths.pyramid_dir)
            .with_context(|| format!("cannot create {}", paths.pyramid_dir.display()))?;
    }
    let mut written = Vec::new();
    for (i, (path, img)) in jobs.iter().enumerate() {
        write_exr(path, img)?;
        written.push(path.clone());
        if i == 0 {
            write_png_preview(&paths.png, img, exposure)?;
            written.push(paths.png.clone());
        }
    }
    Ok(written)
}

impl RenderArgs {
    /// The settings this command line overrides.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            resolution: self.resolution.map(|r| [r.width, r.height]),
            max_vertices: self.max_vertices,
            spp: self.spp,
            aperture: self.aperture,
            focus_distance: None,
            threads: self.threads,
        }
    }
}

/// The scene's warnings (pbrt loader, degenerate triangles), one line
/// each, for stderr: stdout carries only the results.
pub fn warning_lines(scene: &Scene) -> Vec<String> {
    let mut l = Vec::new();
    if scene.degenerate_triangles > 0 {
        l.push(format!(
            "warning    {} degenerate triangles skipped",
            scene.degenerate_triangles
        ));
    }
    l.extend(scene.warnings.iter().map(|w| format!("warning    {w}")));
    l
}

/// The summary line about the scene.
pub fn scene_lines(scene: &Scene) -> Vec<String> {
    vec![format!("scene      {}", scene.summary())]
}

/// Summary lines about a finished render: estimator, settings, time,
/// rays/s, image mean, dropped non-finite samples and the estimator notes.
pub fn output_lines(
    est: &str,
    settings: &RenderSettings,
    output: &RenderOutput,
    elapsed: Duration,
    threads: usize,
) -> Vec<String> {
    let secs = elapsed.as_secs_f64();
    let rays_per_s = if secs > 0.0 {
        output.rays as f64 / secs
    } else {
        0.0
    };
    let m = output.image.mean();
    let mut l = vec![
        format!("estimator  {est}"),
        format!(
            "settings   {} spp, max {} vertices, seed {}, {threads} threads",
            settings.spp, settings.max_vertices, settings.seed
        ),
        format!(
            "time       {secs:.3} s, {} rays, {:.3} Mrays/s",
            output.rays,
            rays_per_s * 1e-6
        ),
        format!("mean       R {:.6e}  G {:.6e}  B {:.6e}", m[0], m[1], m[2]),
        format!("non-finite {} samples dropped", output.nonfinite),
    ];
    l.extend(output.notes.iter().map(|n| format!("note       {n}")));
    l
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let paths = as_usage(OutputPaths::new(&args.out))?;
    paths.check_writable()?;
    let est = as_usage(
        Estimator::parse(&args.estimator)
            .with_context(|| format!("--estimator '{}' (see `mislab list`)", args.estimator)),
    )?;
    if args.pyramid && mislab::transport::pilot::needs_pilot(est.rule()) {
        as_usage::<()>(Err(anyhow::anyhow!(
            "--pyramid is not available for the pilot-based estimator '{}' (docs/estimators.md)",
            est.name()
        )))?;
    }
    let overrides = args.overrides();
    as_usage(overrides.validate(Source::Cli))?;
    // An unknown built-in name is a usage error (exit 2); a scene file that
    // is missing or unreadable is an input error (exit 3).
    let source = scene::resolve(&args.scene, None);
    let names_a_file = args.scene.ends_with(".pbrt") || args.scene.contains('/');
    let source = if names_a_file {
        source?
    } else {
        as_usage(source)?
    };
    let mut scene = source.load()?;
    let effective = overrides.apply(&mut scene, Source::Cli)?;
    let mut settings = RenderSettings {
        pyramid: args.pyramid,
        ..RenderSettings::new(effective.spp, effective.max_vertices, args.seed)
    };
    if let Some(mb) = args.pyramid_memory {
        settings.pyramid_memory = mb.saturating_mul(1 << 20);
    }
    if !args.quiet {
        for w in warning_lines(&scene) {
            eprintln!("{w}");
        }
        // what this estimator cannot produce, said before rendering
        for n in est.coverage_notes(
            scene.camera.is_pinhole(),
            scene.has_delta_material(),
            scene.lights.has_delta(),
            settings.max_vertices,
        ) {
            eprintln!("note: {n}");
        }
    }
    let pool = thread_pool(args.threads, Source::Cli)?;

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let style = ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} spp  eta {eta}",
        )
        .expect("valid progress template");
        ProgressBar::new(settings.spp as u64).with_style(style)
    };
    let progress = |k: u32| bar.set_position(k as u64);
    let start = Instant::now();
    let output = pool.install(|| render(&scene, &est, &settings, &progress));
    let elapsed = start.elapsed();
    bar.finish_and_clear();

    let written = write_outputs(&paths, &output, args.exposure)?;
    if !args.quiet {
        let threads = pool.current_num_threads();
        for line in scene_lines(&scene).into_iter().chain(output_lines(
            &est.name(),
            &settings,
            &output,
            elapsed,
            threads,
        )) {
            println!("{line}");
        }
        let n = written.len();
        let shown: Vec<String> = written
            .iter()
            .take(2)
            .map(|p| p.display().to_string())
            .collect();
        let more = if n > 2 {
            format!(
                " and {} pyramid images in {}",
                n - 2,
                paths.pyramid_dir.display()
            )
        } else {
            String::new()
        };
        println!("wrote      {}{more}", shown.join(", "));
    }
    Ok(())
}
