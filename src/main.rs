//! The `sphere` command line: a thin layer over the library.

#![deny(unsafe_code)]

mod bench_cli;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use sphere::engine::{self, Culling, Precision, RenderOptions};
use sphere::provenance::Provenance;
use sphere::rotation::RotationConvention;
use sphere::settings::{self, Shadows, limits};
use sphere::stepping::Stepping;
use sphere::{Error, Scene, Settings, output};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(name = "sphere", version, about = "A fast, accurate sphere tracer for signed-distance scenes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG, EXR or PPM image.
    Render(Box<RenderArgs>),
    /// Describe what a scene contains (or, with --cpu, which SIMD path runs).
    Info {
        /// The scene file (JSON).
        #[arg(required_unless_present = "cpu")]
        scene: Option<PathBuf>,
        /// Print the instruction set the simd engine uses on this machine.
        #[arg(long)]
        cpu: bool,
        /// Print the scene's description as JSON (the same figures).
        #[arg(long, conflicts_with = "cpu")]
        json: bool,
    },
    /// List the engines (the default first).
    Engines {
        /// As JSON: name, summary and whether it takes --culling.
        #[arg(long)]
        json: bool,
    },
    /// Time engines, precisions, thread counts, sizes and scenes in interleaved rounds.
    Bench(Box<bench_cli::BenchArgs>),
    /// Write a reproducible benchmark scene (a field of objects, most out of view).
    Generate(bench_cli::GenerateArgs),
    /// Evaluate one object's signed distance at points (for checks against meshes).
    Sdf(SdfArgs),
}

#[derive(clap::Args)]
#[command(after_help = "Formats (--format):\n  \
    csv  one point per line, x y z separated by commas or spaces (# comments and empty lines skipped);\n       \
    one distance per line out, in the shortest form that reads back to the same f64\n  \
    f64  raw little-endian f64 triples in (24 bytes a point), one raw f64 a point out")]
struct SdfArgs {
    /// The scene file (JSON).
    scene: PathBuf,
    /// Index of the object in the scene's `objects` (0-based).
    #[arg(long)]
    object: usize,
    /// File of points ("-" or absent: standard input).
    #[arg(long)]
    input: Option<PathBuf>,
    /// File for the distances ("-" or absent: standard output).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Encoding of points and distances.
    #[arg(long, default_value = "csv", value_parser = sphere::probe::PointFormat::NAMES)]
    format: String,
    /// Rotation convention (default: the scene's own).
    #[arg(long, value_parser = RotationConvention::NAMES)]
    rotation_convention: Option<String>,
}

#[derive(clap::Args)]
#[command(after_help = engine_help())]
struct RenderArgs {
    /// The scene file (JSON).
    scene: PathBuf,
    /// Output image; the format follows the extension (.png, .exr, .ppm).
    /// Default: the scene's file name with .png, in the current directory.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Image size as WIDTHxHEIGHT (overrides the scene's render block).
    #[arg(long, value_name = "WxH")]
    size: Option<String>,
    /// Samples per pixel per axis: N gives N×N stratified samples.
    #[arg(long, value_name = "N")]
    spp: Option<u32>,
    /// Engine to render with (see the list below; default: the fastest, simd).
    #[arg(long, default_value = engine::DEFAULT_ENGINE)]
    engine: String,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Number type of the march and the shading.
    #[arg(long, default_value = "f64", value_parser = Precision::NAMES)]
    precision: String,
    /// Print render statistics.
    #[arg(long)]
    stats: bool,
    /// Write the render statistics as JSON to FILE ("-": standard output).
    #[arg(long, value_name = "FILE")]
    stats_json: Option<PathBuf>,
    /// How the simd engine skips objects: "bounded" (default: also those a
    /// step cannot reach, so fewer steps; the image is that of "off" up to
    /// rounding), "exact" (only where a bound proves them farther than the
    /// nearest: the image of "off" to the bit) or "off" (every object at
    /// every step).
    #[arg(long, value_parser = Culling::NAMES)]
    culling: Option<String>,
    /// The same as --culling off.
    #[arg(long, conflicts_with = "culling")]
    no_culling: bool,
    /// Do not leave out what the scene does not need (identity rotations,
    /// shadow rays toward lights behind a surface, reflection rays of
    /// surfaces that do not reflect, a zero specular term): the same image,
    /// more work (simd engine; `sphere info` lists what applies).
    #[arg(long)]
    no_specialization: bool,
    /// Rotation convention: "course" (default) or "sphere" (the C++ SPHERE tracer's).
    #[arg(long, value_parser = RotationConvention::NAMES)]
    rotation_convention: Option<String>,
    /// Shadows: none, hard or soft.
    #[arg(long, value_parser = ["none", "hard", "soft"])]
    shadows: Option<String>,
    /// Penumbra factor k of soft shadows.
    #[arg(long)]
    soft_k: Option<f64>,
    /// Maximum number of reflection bounces.
    #[arg(long)]
    max_depth: Option<u32>,
    /// Maximum march steps per ray.
    #[arg(long)]
    max_steps: Option<u32>,
    /// Hit epsilon.
    #[arg(long)]
    epsilon: Option<f64>,
    /// Keep the hit epsilon absolute even below the spacing of floats at t:
    /// steps can then stall (t + d == t), as the SPHERE authors found in f32
    /// (for studying stalls; see docs/precision.md).
    #[arg(long)]
    no_epsilon_floor: bool,
    /// How marches step: naive (p += s·d, absolute epsilon: the SPHERE
    /// tracer), plain (p = o + t·d), floor (the default: plain with the
    /// epsilon floor), min-step (plain, steps of at least a few ulps of t),
    /// relaxed (floor with over-relaxed steps, ω = 1.6). See docs/precision.md.
    #[arg(long, value_name = "MODE")]
    stepping: Option<String>,
    /// Over-relaxation ω in [1, 2) (Keinert et al. 2014), with the rest of
    /// the chosen stepping mode.
    #[arg(long, value_name = "OMEGA")]
    relaxation: Option<f64>,
    /// Exposure applied before the tone map of PNG and PPM output.
    #[arg(long)]
    exposure: Option<f64>,
}

fn engine_help() -> String {
    let mut s = String::from("Engines:\n");
    for e in engine::engines() {
        s.push_str(&format!("  {:<12} {}\n", e.name(), e.summary()));
    }
    s
}

fn main() -> ExitCode {
    // A panic is a bug, not the user's doing: say so on the first line. The
    // process then exits with Rust's code for a panic, 101 (README, "Exit codes").
    let default_hook = std::panic::take_hook();
    // Said once: the threads of a render may each panic at the same bug.
    let said = std::sync::atomic::AtomicBool::new(false);
    std::panic::set_hook(Box::new(move |info| {
        if !said.swap(true, Ordering::Relaxed) {
            eprintln!("error: internal error (a bug in sphere; please report it with what follows)");
        }
        default_hook(info);
    }));
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(*args),
        Command::Info { scene, cpu, json } => {
            if cpu {
                print!("{}", sphere::info::cpu());
            }
            match scene {
                Some(path) if json => Scene::load(&path).map(|s| println!("{:#}", sphere::info::summary(&s))),
                Some(path) => Scene::load(&path).map(|s| print!("{}", sphere::info::describe(&s))),
                None => Ok(()),
            }
        }
        Command::Engines { json } => {
            let all = sphere::info::engines();
            if json {
                println!("{all:#}");
            } else {
                for e in all.as_array().expect("a list") {
                    println!("{:<12} {}", e["name"].as_str().unwrap_or(""), e["summary"].as_str().unwrap_or(""));
                }
            }
            Ok(())
        }
        Command::Bench(args) => bench_cli::run(*args),
        Command::Generate(args) => bench_cli::generate(args),
        Command::Sdf(args) => sdf(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            // Bad input or usage (the scene, a flag, a file that cannot be read
            // or written) exits 2; 1 is for checks that fail (sphere-tools),
            // 101 for a bug (a panic).
            ExitCode::from(2)
        }
    }
}

fn usage(message: String) -> Error {
    Error::Usage { message }
}

fn render(args: RenderArgs) -> Result<(), Error> {
    let out = args.output.clone().unwrap_or_else(|| default_output(&args.scene));
    output::Format::from_path(&out)?;
    // Every output checked before the render, which may take minutes.
    output::check_writable(&out)?;
    if let Some(path) = args.stats_json.as_ref().filter(|p| p.as_os_str() != "-") {
        output::check_writable(path)?;
    }
    engine::by_name(&args.engine)?;
    let scene_name = args.scene.display().to_string();
    let loading = Instant::now();
    let text = Scene::read_text(&args.scene)?;
    // The file's SHA-256, for the image's header, on a second thread while
    // this one parses the same text (25 MB hash in ~17 ms beside ~150 ms).
    let (scene, scene_sha256) = std::thread::scope(|s| {
        let hashing = s.spawn(|| sphere::provenance::sha256_hex(text.as_bytes()));
        let scene = Scene::from_json(&text, &scene_name);
        (scene, hashing.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    });
    drop(text);
    let scene = scene?;
    let load_time = loading.elapsed();
    let settings = apply_overrides(scene.settings.clone(), &args)?;
    let options = RenderOptions {
        engine: args.engine.clone(),
        precision: Precision::from_name(&args.precision).expect("clap checked the name"),
        threads: args.threads,
        culling: match (&args.culling, args.no_culling) {
            (_, true) => Culling::Off,
            (Some(name), _) => Culling::from_name(name).expect("clap checked the name"),
            (None, false) => Culling::DEFAULT,
        },
        specialize: !args.no_specialization,
    };
    engine::check_magnitudes(&scene, &settings, options.precision, &scene_name)?;
    // Recorded in the image's header (an EXR's attributes, a PNG's text).
    let provenance = Provenance::of_render(&settings, &options, &scene_name, Some(scene_sha256));

    let rows = AtomicU32::new(0);
    // A stand-in for a bug, for tests/cli.rs: a panic inside a band once
    // this many rows are done, to test what a user sees of one.
    let panic_at: Option<u32> = std::env::var("SPHERE_TEST_PANIC_AT_ROW").ok().and_then(|v| v.parse().ok());
    let record = |r: u32| {
        rows.fetch_max(r, Ordering::Relaxed);
        if panic_at.is_some_and(|at| r >= at) {
            panic!("SPHERE_TEST_PANIC_AT_ROW={}: a panic for the tests", panic_at.unwrap_or_default());
        }
    };
    // PNG and PPM are written as the render goes; the file appears when done.
    let rendering = Instant::now();
    let stats = std::thread::scope(|s| {
        let (finished, done) = std::sync::mpsc::channel::<()>();
        let worker = s.spawn(|| {
            // Dropped when the render returns (or panics): that wakes the
            // progress loop at once instead of at its next tick.
            let _finished = finished;
            output::render_to_file(&out, &scene, &settings, &options, &provenance, &record)
        });
        show_progress(&done, &rows, settings.height);
        // A panic there (a bug) goes on as it is: the hook has said so once.
        worker.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })?;
    // What the output took besides the render: an EXR's whole write, the
    // end of a PNG's stream.
    let write_time = rendering.elapsed().saturating_sub(stats.wall_time);

    if args.stats {
        println!("engine: {} ({})", options.engine, options.precision.name());
        println!("image: {}x{}, spp {}x{}", settings.width, settings.height, settings.spp, settings.spp);
        println!("{}", stats.report(settings.width as u64 * settings.height as u64));
        println!(
            "loading the scene: {:.3} s; writing after the render: {:.3} s",
            load_time.as_secs_f64(),
            write_time.as_secs_f64()
        );
    }
    if let Some(path) = &args.stats_json {
        let mut v = stats.to_json(settings.width as u64 * settings.height as u64);
        v["engine"] = options.engine.clone().into();
        v["precision"] = options.precision.name().into();
        v["culling"] = options.culling.name().into();
        v["settings"] = settings.to_json();
        v["load_time"] = load_time.as_secs_f64().into();
        v["write_time"] = write_time.as_secs_f64().into();
        let text = format!("{v:#}\n");
        if path.as_os_str() == "-" {
            print!("{text}");
        } else {
            std::fs::write(path, text)
                .map_err(|e| Error::Io { file: path.display().to_string(), message: e.to_string() })?;
        }
    }
    eprintln!("wrote {} ({:.3} s)", out.display(), stats.wall_time.as_secs_f64());
    Ok(())
}

fn sdf(args: SdfArgs) -> Result<(), Error> {
    use sphere::probe::{self, PointFormat};
    use std::io::{Read, Write};
    let format = PointFormat::from_name(&args.format).expect("clap checked the name");
    let scene = Scene::load(&args.scene)?;
    let convention = args.rotation_convention.as_deref().and_then(RotationConvention::from_name);
    let object = probe::object(&scene, args.object, convention.unwrap_or(scene.settings.rotation_convention))?;
    let io = |file: &Path, e: std::io::Error| Error::Io { file: file.display().to_string(), message: e.to_string() };
    let stdio = |p: &Option<PathBuf>| p.as_ref().is_none_or(|p| p.as_os_str() == "-");
    let input = if stdio(&args.input) {
        let mut buf = Vec::new();
        std::io::stdin().read_to_end(&mut buf).map_err(|e| io(Path::new("<stdin>"), e))?;
        buf
    } else {
        let path = args.input.as_ref().expect("not stdin");
        std::fs::read(path).map_err(|e| io(path, e))?
    };
    let points = probe::read_points(&input, format)?;
    let bytes = probe::write_distances(&probe::distances(&object, &points), format);
    if stdio(&args.output) {
        std::io::stdout().write_all(&bytes).map_err(|e| io(Path::new("<stdout>"), e))
    } else {
        let path = args.output.as_ref().expect("not stdout");
        std::fs::write(path, bytes).map_err(|e| io(path, e))
    }
}

/// A progress bar on stderr once a render has taken more than a moment, and
/// only when stderr is a terminal; returns as soon as `done` disconnects
/// (the render thread dropped its sender). A sleeping poll here cost the
/// user up to 50 ms after every render (10% of a 0.26 s scene0 render).
fn show_progress(done: &std::sync::mpsc::Receiver<()>, rows: &AtomicU32, total: u32) {
    use std::sync::mpsc::RecvTimeoutError;
    let start = Instant::now();
    let mut bar: Option<ProgressBar> = None;
    while let Err(RecvTimeoutError::Timeout) = done.recv_timeout(Duration::from_millis(50)) {
        if bar.is_none() && start.elapsed() > Duration::from_millis(500) && std::io::stderr().is_terminal() {
            let b = ProgressBar::new(total as u64);
            b.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} rows, {elapsed} elapsed, eta {eta}")
                    .expect("the template is valid"),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(rows.load(Ordering::Relaxed) as u64);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.png"))
}

fn apply_overrides(mut s: Settings, a: &RenderArgs) -> Result<Settings, Error> {
    if let Some(size) = &a.size {
        let (w, h) = size
            .split_once(['x', 'X'])
            .and_then(|(w, h)| Some((w.trim().parse::<u64>().ok()?, h.trim().parse::<u64>().ok()?)))
            .ok_or_else(|| usage(format!("--size: expected WIDTHxHEIGHT such as 1000x500, got \"{size}\"")))?;
        settings::check_resolution(w, h).map_err(|why| usage(format!("--size: {why}")))?;
        s.width = w as u32;
        s.height = h as u32;
    }
    if let Some(n) = a.spp {
        if n == 0 || n > limits::MAX_SPP {
            return Err(usage(format!("--spp: must be in 1..={}, got {n}", limits::MAX_SPP)));
        }
        s.spp = n;
    }
    if let Some(name) = &a.rotation_convention {
        s.rotation_convention = RotationConvention::from_name(name).expect("clap checked the name");
    }
    if let Some(name) = &a.shadows {
        s.shadows = match name.as_str() {
            "none" => Shadows::None,
            "hard" => Shadows::Hard,
            // Keep the scene's own k if it already asked for soft shadows.
            _ => match s.shadows {
                Shadows::Soft { k } => Shadows::Soft { k },
                _ => Shadows::Soft { k: sphere::settings::DEFAULT_SOFT_K },
            },
        };
    }
    if let Some(k) = a.soft_k {
        if !(k.is_finite() && k > 0.0) {
            return Err(usage(format!("--soft-k: must be > 0, got {k}")));
        }
        match &mut s.shadows {
            Shadows::Soft { k: old } => *old = k,
            _ => return Err(usage("--soft-k only applies with soft shadows (--shadows soft)".into())),
        }
    }
    if let Some(d) = a.max_depth {
        if d > limits::MAX_DEPTH {
            return Err(usage(format!("--max-depth: must be at most {}, got {d}", limits::MAX_DEPTH)));
        }
        s.max_depth = d;
    }
    if let Some(n) = a.max_steps {
        if n == 0 || n > limits::MAX_STEPS {
            return Err(usage(format!("--max-steps: must be in 1..={}, got {n}", limits::MAX_STEPS)));
        }
        s.max_steps = n;
    }
    if let Some(e) = a.epsilon {
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            return Err(usage(format!("--epsilon: must be in (0, 1), got {e}")));
        }
        s.epsilon = e;
    }
    if let Some(name) = &a.stepping {
        s.stepping = Stepping::from_name(name).ok_or_else(|| {
            let names: Vec<_> = Stepping::PRESETS.iter().map(|(n, _)| *n).collect();
            usage(format!("--stepping: unknown mode '{name}' (expected one of: {})", names.join(", ")))
        })?;
    }
    if let Some(w) = a.relaxation {
        s.stepping.relaxation = w;
    }
    if a.no_epsilon_floor {
        s.stepping.epsilon_floor = false;
    }
    s.stepping.check().map_err(|e| usage(format!("--stepping/--relaxation: {e}")))?;
    if let Some(e) = a.exposure {
        if !(e.is_finite() && e > 0.0) {
            return Err(usage(format!("--exposure: must be > 0, got {e}")));
        }
        s.exposure = e;
    }
    Ok(s)
}
