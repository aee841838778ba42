//! `sphere bench` and `sphere generate` on the command line (part of the
//! binary): flags in, a [`sphere::bench::Plan`] or a generator spec out.

use clap::ValueEnum;
use sphere::bench::{self, BenchScene, Event, Plan};
use sphere::engine::{self, Culling, Precision};
use sphere::scene::generate::{self, Spec};
use sphere::stepping::Stepping;
use sphere::{Error, Scene};
use std::path::{Path, PathBuf};

/// The paper's experiments, as defaults that explicit flags override.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// The speed-up table: every engine, f64 and f32, 1 and 2 threads, 1000x500.
    Speedup,
    /// Time over image size: 200x100 to 2000x1000, every engine, 1 and 2 threads.
    Sizes,
    /// Time over scene size: 1 to 64 objects per kind (generated), 1000x500.
    Objects,
    /// Time over many objects: 1 to 100,000 (generated), simd with every
    /// culling mode, 1000x500.
    Scale,
}

#[derive(clap::Args)]
#[command(after_help = BENCH_HELP)]
pub struct BenchArgs {
    /// Scene files (JSON); named in results by their file stem.
    scenes: Vec<PathBuf>,
    /// Defaults for one of the paper's experiments (see below).
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Image sizes, comma-separated WIDTHxHEIGHT (default: each scene's own).
    #[arg(long, value_delimiter = ',', value_name = "WxH,...")]
    sizes: Option<Vec<String>>,
    /// Also benchmark generated scenes with N objects of each of six kinds.
    #[arg(long, value_delimiter = ',', value_name = "N,...")]
    per_kind: Option<Vec<usize>>,
    /// Also benchmark generated scenes of K objects in all.
    #[arg(long, value_delimiter = ',', value_name = "K,...")]
    objects: Option<Vec<usize>>,
    /// Kinds in generated scenes (default: sphere, box, torus, cone, octahedron, plane).
    #[arg(long, value_delimiter = ',', value_name = "KIND,...")]
    kinds: Vec<String>,
    /// Seed of the generated scenes.
    #[arg(long, default_value_t = 96)]
    scene_seed: u64,
    /// Engines, comma-separated (default: all, in roadmap order).
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    engines: Option<Vec<String>>,
    /// Precisions, comma-separated (default: f64; preset speedup: f64,f32).
    #[arg(long, value_delimiter = ',', value_parser = Precision::NAMES, value_name = "f64,f32")]
    precisions: Option<Vec<String>>,
    /// Culling modes of the simd engine, comma-separated (default: bounded;
    /// preset scale: exact,bounded,off).
    #[arg(long, value_delimiter = ',', value_parser = ["exact", "bounded", "off"], value_name = "MODE,...")]
    cullings: Option<Vec<String>>,
    /// Stepping modes, comma-separated (default: floor, the renderer's
    /// default; see `sphere render --help` and docs/precision.md).
    #[arg(long, value_delimiter = ',', value_parser = ["naive", "plain", "floor", "min-step", "relaxed"], value_name = "MODE,...")]
    steppings: Option<Vec<String>>,
    /// Scenes of more objects run only with culling (without, a render's
    /// time grows with the objects); "none" for no cap [default: none;
    /// preset scale: 1000].
    #[arg(long, value_name = "N")]
    max_objects_unculled: Option<String>,
    /// Thread counts, comma-separated (default: 1 and the number of cores).
    #[arg(long, value_delimiter = ',', value_name = "N,...")]
    threads: Option<Vec<usize>>,
    /// Timed repetitions per configuration (at most) [default: 10].
    #[arg(long)]
    reps: Option<usize>,
    /// Repetitions every configuration gets, even past --max-seconds [default: 3].
    #[arg(long)]
    min_reps: Option<usize>,
    /// Time budget per configuration in seconds of timed renders; "none"
    /// for no budget [default: 60; presets 30].
    #[arg(long, value_name = "SECONDS")]
    max_seconds: Option<String>,
    /// Untimed renders per configuration before the first round.
    #[arg(long, default_value_t = 1)]
    warmup: usize,
    /// Seed of the order within rounds.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the results as CSV (one row per configuration).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the results as JSON (with every time and the paired ratios).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// No progress lines on stderr.
    #[arg(short, long)]
    quiet: bool,
    /// Time whole processes, as a user times them: each timed render is a
    /// `sphere render` child writing a FORMAT image (ppm, the default, as
    /// the peer tracers write; png; exr), from spawn to exit. Without it,
    /// times are the in-process render's (docs/benchmarks.md).
    #[arg(long, value_name = "FORMAT", num_args = 0..=1, default_missing_value = "ppm")]
    process: Option<String>,
}

const BENCH_HELP: &str = "\
Presets (explicit flags override their defaults; SCENE files replace the
generated scene of speedup and sizes):
  speedup  engines all, precisions f64,f32, threads 1,2, sizes 1000x500, scene --per-kind 16
  sizes    sizes 200x100,400x200,800x400,1000x500,1600x800,2000x1000, precisions f64,
           threads 1,2, scene --per-kind 16
  objects  --per-kind 1,2,4,8,16,32,64, sizes 1000x500, precisions f64, threads 1,2
  scale    --objects 1,16,96,1000,10000,100000, engines simd, cullings exact,bounded,off,
           --max-objects-unculled 1000, sizes 1000x500, threads 2
Presets cap each configuration at 30 s of timed renders (--max-seconds), at
least 3 repetitions (--min-reps). The method is in docs/benchmarks.md.";

fn usage(message: String) -> Error {
    Error::Usage { message }
}

fn scene_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

/// The plan the flags ask for.
fn plan(a: &BenchArgs) -> Result<Plan, Error> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let preset = a.preset;
    let list = |xs: &[&str]| xs.iter().map(|s| s.to_string()).collect::<Vec<_>>();

    let (mut per_kind, mut objects) = (a.per_kind.clone().unwrap_or_default(), a.objects.clone().unwrap_or_default());
    let explicit_scenes = !a.scenes.is_empty() || !per_kind.is_empty() || !objects.is_empty();
    if !explicit_scenes {
        match preset {
            Some(Preset::Speedup | Preset::Sizes) => per_kind = vec![16],
            Some(Preset::Objects) => per_kind = vec![1, 2, 4, 8, 16, 32, 64],
            Some(Preset::Scale) => objects = vec![1, 16, 96, 1000, 10_000, 100_000],
            None => {}
        }
    }
    let sizes = match (&a.sizes, preset) {
        (Some(s), _) => s.clone(),
        (None, Some(Preset::Sizes)) => list(&["200x100", "400x200", "800x400", "1000x500", "1600x800", "2000x1000"]),
        (None, Some(_)) => list(&["1000x500"]),
        (None, None) => Vec::new(),
    };
    let sizes = sizes.iter().map(|s| bench::parse_size(s, "--sizes")).collect::<Result<Vec<_>, _>>()?;
    let engines = match (&a.engines, preset) {
        (Some(e), _) => e.clone(),
        (None, Some(Preset::Scale)) => list(&["simd"]),
        (None, _) => engine::engines().iter().map(|e| e.name().to_string()).collect(),
    };
    let precisions = match (&a.precisions, preset) {
        (Some(p), _) => p.clone(),
        (None, Some(Preset::Speedup)) => list(&["f64", "f32"]),
        (None, _) => list(&["f64"]),
    };
    let precisions = precisions.iter().map(|p| Precision::from_name(p).expect("clap checked the name")).collect();
    let threads = match (&a.threads, preset) {
        (Some(t), _) => t.clone(),
        (None, Some(Preset::Scale)) => vec![2],
        (None, Some(_)) => vec![1, 2],
        (None, None) => {
            let mut t = vec![1, cores];
            t.dedup();
            t
        }
    };
    let cullings = match (&a.cullings, preset) {
        (Some(c), _) => c.clone(),
        (None, Some(Preset::Scale)) => list(&["exact", "bounded", "off"]),
        (None, _) => list(&[Culling::DEFAULT.name()]),
    };
    let cullings = cullings.iter().map(|c| Culling::from_name(c).expect("clap checked the name")).collect();
    let steppings = match &a.steppings {
        Some(names) => names
            .iter()
            .map(|n| Stepping::PRESETS.iter().find(|(p, _)| p == n).map(|(p, _)| *p).expect("clap checked the name"))
            .collect(),
        None => vec![bench::DEFAULT_STEPPING],
    };
    let max_objects_unculled = match (a.max_objects_unculled.as_deref(), preset) {
        (Some("none"), _) => None,
        (Some(n), _) => Some(n.parse::<usize>().map_err(|_| {
            usage(format!("--max-objects-unculled: expected a number of objects or \"none\", got \"{n}\""))
        })?),
        (None, Some(Preset::Scale)) => Some(1000),
        (None, _) => None,
    };
    let max_seconds = match a.max_seconds.as_deref() {
        Some("none") => None,
        Some(s) => Some(
            s.parse::<f64>()
                .map_err(|_| usage(format!("--max-seconds: expected a number of seconds or \"none\", got \"{s}\"")))?,
        ),
        None => Some(if preset.is_some() { 30.0 } else { 60.0 }),
    };

    let kinds: Vec<&str> = a.kinds.iter().map(String::as_str).collect();
    let process = match &a.process {
        Some(format) => {
            let binary =
                std::env::current_exe().map_err(|e| usage(format!("--process: cannot find the sphere binary: {e}")))?;
            let dir = std::env::temp_dir().join(format!("sphere-bench-{}", std::process::id()));
            std::fs::create_dir_all(&dir)
                .map_err(|e| Error::Io { file: dir.display().to_string(), message: e.to_string() })?;
            Some(bench::Process { binary, dir, format: format.clone() })
        }
        None => None,
    };
    let mut scenes = Vec::new();
    for path in &a.scenes {
        scenes.push(BenchScene { name: scene_name(path), scene: Scene::load(path)?, file: Some(path.clone()) });
    }
    // Generated scenes are written out for whole-process timing.
    let generated = |spec: Spec| -> Result<BenchScene, Error> {
        let file = match &process {
            Some(p) => {
                let file = p.dir.join(format!("{}.json", spec.label));
                std::fs::write(&file, spec.to_json())
                    .map_err(|e| Error::Io { file: file.display().to_string(), message: e.to_string() })?;
                Some(file)
            }
            None => None,
        };
        Ok(BenchScene { name: spec.label.clone(), scene: spec.scene()?, file })
    };
    for &n in &per_kind {
        scenes.push(generated(Spec::per_kind(n, &kinds, a.scene_seed)?)?);
    }
    for &k in &objects {
        scenes.push(generated(Spec::objects(k, &kinds, a.scene_seed)?)?);
    }
    let reps = a.reps.unwrap_or(10);
    let plan = Plan {
        scenes,
        sizes,
        engines,
        precisions,
        threads,
        cullings,
        steppings,
        max_objects_unculled,
        reps,
        min_reps: a.min_reps.unwrap_or_else(|| reps.min(3)),
        max_seconds,
        warmup: a.warmup,
        seed: a.seed,
        process,
    };
    plan.check()?;
    Ok(plan)
}

pub fn run(a: BenchArgs) -> Result<(), Error> {
    // Refuse unwritable outputs before spending minutes on renders.
    for path in [&a.csv, &a.json].into_iter().flatten() {
        sphere::output::check_writable(path)?;
    }
    let plan = plan(&a)?;
    let result = run_plan(&a, &plan);
    if let Some(p) = &plan.process {
        let _ = std::fs::remove_dir_all(&p.dir);
    }
    result
}

fn run_plan(a: &BenchArgs, plan: &Plan) -> Result<(), Error> {
    let total = plan.configs().len();
    let quiet = a.quiet;
    let mut done = 0;
    let report = bench::run(plan, &mut |e| {
        if quiet {
            return;
        }
        match e {
            Event::Warmup { config, seconds } => eprintln!("warm-up  {:<48} {seconds:.4} s", config.label()),
            Event::Timed { round, config, seconds } => {
                done += 1;
                eprintln!(
                    "round {:>2} {:<48} {seconds:.4} s  ({done} renders, {total} configurations)",
                    round + 1,
                    config.label()
                );
            }
        }
    })?;
    print!("{}", bench::to_table(&report));
    if let Some(path) = &a.csv {
        write(path, &bench::to_csv(&report))?;
    }
    if let Some(path) = &a.json {
        let json = serde_json::to_string_pretty(&report).expect("the report serialises");
        write(path, &(json + "\n"))?;
    }
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<(), Error> {
    std::fs::write(path, text).map_err(|e| Error::Io { file: path.display().to_string(), message: e.to_string() })?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

#[derive(clap::Args)]
pub struct GenerateArgs {
    /// N objects of each kind (6 N in all).
    #[arg(long, value_name = "N", conflicts_with = "objects", required_unless_present = "objects")]
    per_kind: Option<usize>,
    /// K objects in all, spread evenly over the kinds.
    #[arg(long, value_name = "K")]
    objects: Option<usize>,
    /// Kinds to use, comma-separated (default: sphere, box, torus, cone, octahedron, plane).
    #[arg(long, value_delimiter = ',', value_name = "KIND,...")]
    kinds: Vec<String>,
    /// Seed: the same seed and counts give the same file.
    #[arg(long, default_value_t = 96)]
    seed: u64,
    /// The scene file to write.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn generate(a: GenerateArgs) -> Result<(), Error> {
    let kinds: Vec<&str> = a.kinds.iter().map(String::as_str).collect();
    let spec = match (a.per_kind, a.objects) {
        (Some(n), _) => Spec::per_kind(n, &kinds, a.seed)?,
        (None, Some(k)) => Spec::objects(k, &kinds, a.seed)?,
        (None, None) => unreachable!("clap requires one of them"),
    };
    sphere::output::check_writable(&a.output)?;
    let counts: Vec<String> =
        generate::KINDS.iter().zip(spec.counts).filter(|(_, n)| *n > 0).map(|(k, n)| format!("{k} {n}")).collect();
    std::fs::write(&a.output, spec.to_json())
        .map_err(|e| Error::Io { file: a.output.display().to_string(), message: e.to_string() })?;
    eprintln!("wrote {}: {} objects ({}), seed {}", a.output.display(), spec.total(), counts.join(", "), a.seed);
    Ok(())
}
