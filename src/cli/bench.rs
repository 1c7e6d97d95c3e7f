//! `mislab bench`: throughput and memory of whole renders, one line per
//! configuration (estimator × thread count), plus the ratios (n threads /
//! 1 thread, pyramid / plain, against SmallVCM) measured side by side in the
//! same run.
//!
//! Every configuration runs in a fresh child process of the same binary
//! (the hidden `bench --one` mode), so that the peak resident set size
//! (`VmHWM` of `/proc/self/status`) belongs to that configuration alone.
//! The child loads the scene, renders without writing any file and prints
//! one JSON line; the wall time is that of `render` only (scene loading and
//! BVH build excluded). Figures:
//! - paths/s = pixels × spp / wall seconds (one eye and one light subpath
//!   per pixel per pass, as SmallVCM counts its iterations);
//! - rays/s = closest-hit plus shadow rays / wall seconds;
//! - CPU s = user + system time of the child (`/proc/self/stat`), which
//!   shows how much of the wall time the machine actually gave us; on a
//!   loaded machine paths per CPU second is the fairer single-core figure,
//!   and the CPU-time ratio of n threads to one shows the work the threads
//!   add (1.0: none), which wall-clock scaling cannot show when the cores
//!   are shared.
//!
//! An estimator name followed by `+pyramid` also accumulates every strategy
//! C[i,j] separately (`render --pyramid`, without writing the images).

use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use mislab::scene;
use mislab::settings::{thread_pool, Overrides, Source};
use mislab::transport::{render, Estimator, RenderSettings};
use serde::{Deserialize, Serialize};

use super::render::{parse_resolution, Resolution};

mod ratios;
use ratios::{ratio_lines, summary_lines};

/// SmallVCM's bidirectional path tracer on a 2-core machine of this kind
/// (the "published" figures the ratios are also given against):
/// paths/s on one and on two threads, peak RSS in MB (scene 1, 512×512,
/// 16 iterations).
pub const SMALLVCM_PATHS_1T: f64 = 204e3;
pub const SMALLVCM_PATHS_2T: f64 = 365e3;
pub const SMALLVCM_RSS_MB: f64 = 128.0;

/// Arguments of `mislab bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Built-in scene name or pbrt-v4 scene file.
    #[arg(long, default_value = "smallvcm-mirror")]
    pub scene: String,
    /// Image resolution WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_resolution, default_value = "512x512")]
    pub resolution: Resolution,
    /// Samples (passes) per pixel.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Maximum number of path vertices (camera and light vertex included).
    #[arg(long, default_value_t = 11)]
    pub max_vertices: u32,
    /// Comma-separated estimators; append `+pyramid` to accumulate every strategy.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "balance,family:i=-1,family:j=0,balance+pyramid"
    )]
    pub estimators: Vec<String>,
    /// Comma-separated thread counts [default: 1 and all cores].
    #[arg(long, value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Seed of the random sequences.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A SmallVCM binary to time side by side (`-s 1 -a bpt -i SPP`, pinned
    /// to the first N cores with `taskset` for N threads); needs the default
    /// scene, 512x512 and 11 vertices, which is what SmallVCM renders.
    /// Repeatable (e.g. its Makefile build and a `-march=native` build):
    /// every binary gets its own rows and ratios.
    #[arg(long)]
    pub smallvcm: Vec<std::path::PathBuf>,
    /// The `+pyramid` renders' memory budget in MB (`render
    /// --pyramid-memory`): 0 renders tile-major whenever that is estimated
    /// smaller, a large value always pass-major.
    #[arg(long, value_name = "MB")]
    pub pyramid_memory: Option<u64>,
    /// Measure every configuration this many times, round after round
    /// (each round runs all of them back to back), and give each ratio as
    /// the median of its per-round values, with every round's value: on a
    /// machine whose speed drifts, one run's ratio can be off by 10 %.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub rounds: u32,
    /// `rays`: the BVH alone on rays from a file (`cli::rays`).
    #[command(subcommand)]
    pub mode: Option<super::rays::BenchMode>,
    /// Run one configuration in this process and print it as JSON (used by
    /// the parent for a fresh process per configuration).
    #[arg(long, hide = true)]
    pub one: bool,
    /// Print the whole benchmark as one JSON document (README "Benchmarks");
    /// the rows then go to stderr as they are measured.
    #[arg(long)]
    pub json: bool,
    /// With --json: no rows on stderr while measuring.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One configuration in `mislab bench --json`: the measurement and the
/// figures derived from it.
#[derive(Clone, Debug, Serialize)]
pub struct MeasurementJson {
    #[serde(flatten)]
    pub m: Measurement,
    pub paths_per_s: f64,
    pub rays_per_s: f64,
    pub paths_per_cpu_s: f64,
}

/// The whole benchmark (`mislab bench --json`).
#[derive(Clone, Debug, Serialize)]
pub struct BenchJson {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_vertices: u32,
    pub seed: u64,
    pub cores: usize,
    /// 1, 5 and 15 minute load averages when the benchmark started.
    pub load_average: [f64; 3],
    /// `--rounds`: how many times every configuration was measured.
    pub rounds: u32,
    pub measurements: Vec<MeasurementJson>,
    /// The ratio lines of the text output (scaling, pyramid, SmallVCM):
    /// with several rounds, the medians over the rounds.
    pub ratios: Vec<String>,
    /// The ratio lines of each round.
    pub round_ratios: Vec<Vec<String>>,
}

impl BenchArgs {
    /// The settings of one configuration on `threads` threads.
    fn overrides(&self, threads: Option<usize>) -> Overrides {
        Overrides {
            resolution: Some([self.resolution.width, self.resolution.height]),
            max_vertices: Some(self.max_vertices),
            spp: Some(self.spp),
            threads,
            ..Default::default()
        }
    }
}

/// What one configuration measured (the child's JSON line).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    pub estimator: String,
    pub threads: usize,
    pub paths: u64,
    pub rays: u64,
    pub wall_s: f64,
    pub cpu_s: f64,
    pub rss_mb: f64,
    pub mean: [f64; 3],
    /// The round (1-based) of `--rounds` it was measured in.
    #[serde(default)]
    pub round: u32,
}

impl Measurement {
    pub fn paths_per_s(&self) -> f64 {
        self.paths as f64 / self.wall_s.max(1e-9)
    }
    /// Paths per CPU second: the single-core speed, robust to machine load.
    pub fn paths_per_cpu_s(&self) -> f64 {
        self.paths as f64 / self.cpu_s.max(1e-9)
    }
    pub fn rays_per_s(&self) -> f64 {
        self.rays as f64 / self.wall_s.max(1e-9)
    }
}

/// An estimator entry: its name and whether `+pyramid` was asked for.
fn split_pyramid(entry: &str) -> (&str, bool) {
    match entry.trim().strip_suffix("+pyramid") {
        Some(e) => (e.trim(), true),
        None => (entry.trim(), false),
    }
}

/// Peak resident set size of this process in MB (`VmHWM`), 0 if unknown.
pub fn peak_rss_mb() -> f64 {
    procfs::process::Process::myself().map_or(0.0, |p| peak_rss_mb_of(&p))
}

/// `VmHWM` of process `p` (`/proc/<pid>/status`, via `procfs`) in MB, 0
/// if unknown.
fn peak_rss_mb_of(p: &procfs::process::Process) -> f64 {
    p.status()
        .ok()
        .and_then(|s| s.vmhwm)
        .map_or(0.0, |kb| kb as f64 / 1024.0)
}

/// User + system CPU seconds of this process (all threads), 0 if unknown.
pub fn cpu_seconds() -> f64 {
    procfs::process::Process::myself().map_or(0.0, |p| cpu_seconds_of(&p))
}

/// User + system CPU seconds of process `p` (`utime + stime` of
/// `/proc/<pid>/stat`, in clock ticks of `procfs::ticks_per_second`).
fn cpu_seconds_of(p: &procfs::process::Process) -> f64 {
    p.stat().map_or(0.0, |s| {
        (s.utime + s.stime) as f64 / procfs::ticks_per_second().max(1) as f64
    })
}

/// The 1, 5 and 15 minute load averages (`/proc/loadavg`), zeros if unknown.
pub fn load_average() -> [f64; 3] {
    use procfs::Current;
    procfs::LoadAverage::current().map_or([0.0; 3], |l| {
        [l.one as f64, l.five as f64, l.fifteen as f64]
    })
}

/// The child: one render of one configuration, measured.
fn run_one(args: &BenchArgs) -> Result<Measurement> {
    let [entry] = args.estimators.as_slice() else {
        bail!("bench --one takes exactly one estimator");
    };
    let (name, pyramid) = split_pyramid(entry);
    let est = Estimator::parse(name)?;
    let threads = *args.threads.first().unwrap_or(&1);
    let mut scene = scene::resolve(&args.scene, None)?.load()?;
    let effective = args
        .overrides(Some(threads))
        .apply(&mut scene, Source::Cli)?;
    let mut settings = RenderSettings::new(effective.spp, effective.max_vertices, args.seed);
    settings.pyramid = pyramid;
    if let Some(mb) = args.pyramid_memory {
        settings.pyramid_memory = mb.saturating_mul(1 << 20);
    }
    let pool = thread_pool(Some(threads), Source::Cli)?;
    let cpu0 = cpu_seconds();
    let start = Instant::now();
    let out = pool.install(|| render(&scene, &est, &settings, &|_| {}));
    let wall_s = start.elapsed().as_secs_f64();
    let cpu_s = cpu_seconds() - cpu0;
    Ok(Measurement {
        estimator: entry.trim().to_string(),
        threads,
        paths: scene.camera.pixel_count() as u64 * args.spp as u64,
        rays: out.rays,
        wall_s,
        cpu_s,
        rss_mb: peak_rss_mb(),
        mean: out.image.mean(),
        round: 0,
    })
}

/// The estimator column of SmallVCM's rows (prefix; `#k` is appended
/// for the k-th of several `--smallvcm` binaries).
const SMALLVCM_ROW: &str = "SmallVCM bpt";

/// Row name of the `k`-th (0-based) of `n` SmallVCM binaries.
fn smallvcm_row(k: usize, n: usize) -> String {
    if n == 1 {
        SMALLVCM_ROW.to_string()
    } else {
        format!("{SMALLVCM_ROW} #{}", k + 1)
    }
}

/// Times SmallVCM (`-s 1 -a bpt -i spp`) on `threads` cores: wall time,
/// and the peak RSS read from `/proc/<pid>/status` while it runs. With
/// fewer threads than cores it is pinned with `taskset` (SmallVCM uses
/// every core through OpenMP and has no thread option).
fn smallvcm_one(
    bin: &std::path::Path,
    row: String,
    spp: u32,
    threads: usize,
    all: usize,
) -> Result<Measurement> {
    let out =
        std::env::temp_dir().join(format!("mislab-bench-smallvcm-{}.hdr", std::process::id()));
    let mut cmd = if threads < all {
        let mut c = Command::new("taskset");
        c.args(["-c", &format!("0-{}", threads - 1)]).arg(bin);
        c
    } else {
        Command::new(bin)
    };
    cmd.args(["-s", "1", "-a", "bpt", "-i", &spp.to_string()])
        .arg("-o")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    let start = Instant::now();
    let mut child = cmd
        .spawn()
        .with_context(|| format!("cannot run SmallVCM {}", bin.display()))?;
    // taskset exec's SmallVCM in the same process, so the pid is SmallVCM's.
    let proc = procfs::process::Process::new(child.id() as i32).ok();
    let (mut rss_mb, mut cpu_s) = (0.0f64, 0.0f64);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if let Some(p) = &proc {
            rss_mb = rss_mb.max(peak_rss_mb_of(p));
            cpu_s = cpu_s.max(cpu_seconds_of(p));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let wall_s = start.elapsed().as_secs_f64();
    std::fs::remove_file(&out).ok();
    if !status.success() {
        bail!("SmallVCM {} failed on {threads} thread(s)", bin.display());
    }
    Ok(Measurement {
        estimator: row,
        threads,
        paths: 512 * 512 * spp as u64,
        rays: 0,
        wall_s,
        cpu_s,
        rss_mb,
        mean: [0.0; 3],
        round: 0,
    })
}

/// Runs one configuration in a fresh child process.
fn spawn_one(args: &BenchArgs, entry: &str, threads: usize) -> Result<Measurement> {
    let exe = std::env::current_exe().context("cannot find the mislab binary")?;
    let r = args.resolution;
    let out = Command::new(exe)
        .arg("bench")
        .arg("--one")
        .args(["--scene", &args.scene])
        .args(["--resolution", &format!("{}x{}", r.width, r.height)])
        .args(["--spp", &args.spp.to_string()])
        .args(["--max-vertices", &args.max_vertices.to_string()])
        .args(["--seed", &args.seed.to_string()])
        .args(["--threads", &threads.to_string()])
        .arg(format!("--estimators={entry}"))
        .args(
            (args.pyramid_memory.iter())
                .flat_map(|mb| ["--pyramid-memory".to_string(), mb.to_string()]),
        )
        .output()
        .context("cannot run the benchmark child process")?;
    if !out.status.success() {
        bail!(
            "benchmark of '{entry}' on {threads} threads failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or("");
    serde_json::from_str(line).with_context(|| format!("unreadable child output '{line}'"))
}

fn row(m: &Measurement) -> String {
    format!(
        "{:<18} {:>3} {:>11.0} {:>9.3} {:>8.1} {:>8.3} {:>7.2} {:>11.0}   {:.5} {:.5} {:.5}",
        m.estimator,
        m.threads,
        m.paths_per_s(),
        m.rays_per_s() * 1e-6,
        m.rss_mb,
        m.wall_s,
        m.cpu_s,
        m.paths_per_cpu_s(),
        m.mean[0],
        m.mean[1],
        m.mean[2]
    )
}

pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(super::rays::BenchMode::Rays(r)) = &args.mode {
        return super::rays::run(r);
    }
    if args.one {
        let m = run_one(args)?;
        println!("{}", serde_json::to_string(&m)?);
        return Ok(());
    }
    super::output::as_usage(args.overrides(None).validate(Source::Cli))?;
    for e in &args.estimators {
        super::output::as_usage(
            Estimator::parse(split_pyramid(e).0).with_context(|| format!("--estimators '{e}'")),
        )?;
    }
    if !args.smallvcm.is_empty()
        && (args.scene != "smallvcm-mirror"
            || (args.resolution.width, args.resolution.height) != (512, 512)
            || args.max_vertices != 11)
    {
        return Err(super::output::usage("--smallvcm renders SmallVCM's scene 1 at 512x512 with path length 10: use the default --scene, --resolution and --max-vertices"));
    }
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut threads = args.threads.clone();
    if threads.is_empty() {
        threads = vec![1, all];
    }
    threads.dedup();
    for &t in &threads {
        super::output::as_usage(args.overrides(Some(t)).validate(Source::Cli))?;
    }
    let r = args.resolution;
    let load = load_average();
    // With --json, stdout holds only the JSON document; the rows are progress.
    let say = |line: String| {
        if !args.json {
            println!("{line}");
        } else if !args.quiet {
            eprintln!("{line}");
        }
    };
    say(format!(
        "bench    {} at {}x{}, {} spp, max {} vertices, seed {}; {all} cores, load average {:.2} {:.2} {:.2}",
        args.scene, r.width, r.height, args.spp, args.max_vertices, args.seed, load[0], load[1], load[2]
    ));
    say(format!(
        "{:<18} {:>3} {:>11} {:>9} {:>8} {:>8} {:>7} {:>11}   mean R G B",
        "estimator", "thr", "paths/s", "Mrays/s", "RSS MB", "wall s", "CPU s", "paths/CPU-s"
    ));
    let n_svcm = args.smallvcm.len();
    for (k, bin) in args.smallvcm.iter().enumerate() {
        if n_svcm > 1 {
            say(format!(
                "{:<18} = {}",
                smallvcm_row(k, n_svcm),
                bin.display()
            ));
        }
    }
    let mut rounds = Vec::new();
    for round in 1..=args.rounds {
        if args.rounds > 1 {
            say(format!(
                "round {round} of {}, load average {:.2}",
                args.rounds,
                load_average()[0]
            ));
        }
        let mut ms = Vec::new();
        // Thread counts side by side for each estimator, so that a change
        // of machine load affects both members of a ratio alike.
        for e in &args.estimators {
            for &t in &threads {
                ms.push(spawn_one(args, e.trim(), t)?);
                say(row(ms.last().unwrap()));
            }
        }
        for (k, bin) in args.smallvcm.iter().enumerate() {
            for &t in &threads {
                ms.push(smallvcm_one(
                    bin,
                    smallvcm_row(k, n_svcm),
                    args.spp,
                    t,
                    all,
                )?);
                say(row(ms.last().unwrap()));
            }
        }
        for m in &mut ms {
            m.round = round;
        }
        rounds.push(ms);
    }
    let round_ratios: Vec<Vec<String>> =
        rounds.iter().map(|ms| ratio_lines(ms, &threads)).collect();
    let ratios = if rounds.len() == 1 {
        round_ratios[0].clone()
    } else {
        summary_lines(&rounds, &threads)
    };
    if !args.json {
        for line in &ratios {
            println!("{line}");
        }
        return Ok(());
    }
    super::output::print_json(&BenchJson {
        scene: args.scene.clone(),
        width: r.width,
        height: r.height,
        spp: args.spp,
        max_vertices: args.max_vertices,
        seed: args.seed,
        cores: all,
        load_average: load,
        rounds: args.rounds,
        measurements: rounds
            .into_iter()
            .flatten()
            .map(|m| MeasurementJson {
                paths_per_s: m.paths_per_s(),
                rays_per_s: m.rays_per_s(),
                paths_per_cpu_s: m.paths_per_cpu_s(),
                m,
            })
            .collect(),
        ratios,
        round_ratios,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pyramid_suffix_and_proc_readers() {
        assert_eq!(split_pyramid("balance+pyramid"), ("balance", true));
        assert_eq!(split_pyramid(" family:j=0 "), ("family:j=0", false));
        assert!(peak_rss_mb() > 0.0);
        assert!(cpu_seconds() >= 0.0);
    }
}
