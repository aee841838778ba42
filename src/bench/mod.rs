//! `sphere bench`: engines × precisions × threads × image sizes × scenes,
//! timed in interleaved rounds, with medians, confidence intervals and paired
//! speed-ups (the method is in `docs/benchmarks.md`).
//!
//! A [`Plan`] lists what to run; [`run`] warms every configuration up, then
//! runs round after round, each round timing every still-active
//! configuration once in a shuffled order, so that slow drifts of the
//! machine (other jobs, clock changes, heat) fall on all configurations
//! alike instead of on whichever ran last. A configuration leaves the
//! rounds once it has its repetitions, or once its time budget is spent and
//! it has the minimum repetitions. [`Report`] holds the results; `report.rs`
//! prints and writes them.

mod machine;
mod report;
pub mod stats;

pub use machine::Machine;
pub use report::{CSV_COLUMNS, to_csv, to_table};
pub use stats::Interval;

use crate::engine::{self, Culling, Precision, RenderOptions};
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::scene::Scene;
use crate::settings;
use crate::stats::Counters;
use crate::stepping::Stepping;
use serde::Serialize;

/// The stepping mode of a plan that names none: the renderer's default.
pub const DEFAULT_STEPPING: &str = "floor";

/// The confidence level of every interval.
pub const LEVEL: f64 = 0.95;

/// A scene to benchmark, with the name results carry.
pub struct BenchScene {
    /// The file stem (`bench96`) or the generator's label (`gen-pk16-s96`).
    pub name: String,
    pub scene: Scene,
    /// The scene's file, which whole-process timing ([`Plan::process`])
    /// hands to `sphere render`.
    pub file: Option<std::path::PathBuf>,
}

/// Whole-process timing: each timed render is a `sphere render` child
/// process, timed from its start to its exit, as a user times it (loading
/// the scene, starting threads, preparing, rendering, writing the image).
#[derive(Clone, Debug)]
pub struct Process {
    /// The `sphere` binary to run (the running one, for `sphere bench`).
    pub binary: std::path::PathBuf,
    /// Where the children write their images and statistics.
    pub dir: std::path::PathBuf,
    /// The image format they write: `ppm` (what the peer tracers write),
    /// `png` or `exr`.
    pub format: String,
}

/// Everything to run.
pub struct Plan {
    pub scenes: Vec<BenchScene>,
    /// Image sizes; empty means each scene's own.
    pub sizes: Vec<(u32, u32)>,
    pub engines: Vec<String>,
    pub precisions: Vec<Precision>,
    pub threads: Vec<usize>,
    /// Culling modes of the engines that cull (`simd`); the others run once.
    pub cullings: Vec<Culling>,
    /// Stepping modes, by preset name (`Stepping::PRESETS`).
    pub steppings: Vec<&'static str>,
    /// Scenes of more objects are not run without culling (culling off, or
    /// an engine that does not cull), whose time grows with the objects.
    pub max_objects_unculled: Option<usize>,
    /// Timed repetitions per configuration (at most).
    pub reps: usize,
    /// Repetitions a configuration gets even past its time budget.
    pub min_reps: usize,
    /// Time budget per configuration, seconds of timed renders; `None` for
    /// no budget.
    pub max_seconds: Option<f64>,
    /// Untimed renders per configuration before the first round.
    pub warmup: usize,
    /// Seed of the order within rounds.
    pub seed: u64,
    /// Time whole `sphere render` processes instead of in-process renders.
    pub process: Option<Process>,
}

/// One configuration: which scene, size, engine, precision, threads and
/// culling.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Config {
    pub scene: String,
    pub objects: usize,
    pub width: u32,
    pub height: u32,
    pub engine: String,
    pub precision: &'static str,
    pub threads: usize,
    /// The culling mode, or "-" for an engine that does not cull.
    pub culling: &'static str,
    /// The stepping mode (a preset name of `Stepping::PRESETS`).
    pub stepping: &'static str,
}

impl Config {
    pub fn label(&self) -> String {
        let culling = if self.culling == "-" { String::new() } else { format!(" culling {}", self.culling) };
        let stepping =
            if self.stepping == DEFAULT_STEPPING { String::new() } else { format!(" stepping {}", self.stepping) };
        format!(
            "{} {}x{} {} {} t{}{culling}{stepping}",
            self.scene, self.width, self.height, self.engine, self.precision, self.threads
        )
    }
}

/// The work counters of a render, as reported.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Work {
    pub primary_rays: u64,
    pub shadow_rays: u64,
    pub reflection_rays: u64,
    pub steps: u64,
    pub sdf_evals: u64,
    /// Floating-point operations (0 unless built with the `flops` feature).
    pub flops: u64,
}

impl From<Counters> for Work {
    fn from(c: Counters) -> Work {
        Work {
            primary_rays: c.primary_rays,
            shadow_rays: c.shadow_rays,
            reflection_rays: c.reflection_rays,
            steps: c.steps,
            sdf_evals: c.sdf_evals,
            flops: c.flops,
        }
    }
}

/// What one configuration measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfigResult {
    #[serde(flatten)]
    pub config: Config,
    /// Seconds of each timed render, in round order.
    pub times_s: Vec<f64>,
    /// Median time and its confidence interval, seconds.
    pub time: Interval,
    pub mpixel_per_s: f64,
    /// Speed-up over `baseline` at the same scene, size, precision and
    /// threads (median of per-round ratios); `None` for the baseline
    /// itself or when it did not run.
    pub vs_baseline: Option<Interval>,
    pub work: Work,
}

/// The speed-up of configuration `b` over `a`, which differ in one factor.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ratio {
    /// `engine`, `precision` or `threads`.
    pub factor: &'static str,
    pub a: Config,
    pub b: Config,
    /// Median and interval of `t_a / t_b` over the rounds both ran.
    pub speedup: Interval,
    /// The exact sign test's p-value of "neither is faster" over those
    /// rounds ([`stats::sign_test`]): below 0.05, the times differ.
    pub p_value: f64,
}

/// How the numbers were taken, recorded with them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Method {
    pub reps: usize,
    pub min_reps: usize,
    pub max_seconds_per_config: Option<f64>,
    pub warmup: usize,
    pub order_seed: u64,
    pub rounds: usize,
    pub order: &'static str,
    /// What a time is: the in-process render or the whole process.
    pub timing: String,
    pub interval: &'static str,
    pub ratio: &'static str,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub machine: Machine,
    pub method: Method,
    pub configs: Vec<ConfigResult>,
    pub ratios: Vec<Ratio>,
}

/// What [`run`] tells its caller as it goes.
pub enum Event<'a> {
    Warmup { config: &'a Config, seconds: f64 },
    Timed { round: usize, config: &'a Config, seconds: f64 },
}

/// Parses `WIDTHxHEIGHT`; `flag` names the option in the error.
pub fn parse_size(text: &str, flag: &str) -> Result<(u32, u32)> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u64>().ok()?, h.trim().parse::<u64>().ok()?)))
        .ok_or_else(|| usage(format!("{flag}: expected WIDTHxHEIGHT such as 1000x500, got \"{text}\"")))?;
    settings::check_resolution(w, h).map_err(|why| usage(format!("{flag}: {why}")))?;
    Ok((w as u32, h as u32))
}

fn usage(message: String) -> Error {
    Error::Usage { message }
}

impl Plan {
    /// Checks the plan; every message names the flag to change.
    pub fn check(&self) -> Result<()> {
        if self.scenes.is_empty() {
            return Err(usage("nothing to benchmark: give a SCENE file, --per-kind, --objects or --preset".into()));
        }
        if self.engines.is_empty() {
            return Err(usage("--engines: give at least one engine".into()));
        }
        for e in &self.engines {
            engine::by_name(e).map_err(|err| usage(format!("--engines: {err}")))?;
        }
        if self.precisions.is_empty() {
            return Err(usage("--precisions: give at least one precision".into()));
        }
        if self.cullings.is_empty() {
            return Err(usage("--cullings: give at least one culling mode".into()));
        }
        if self.steppings.is_empty() {
            return Err(usage("--steppings: give at least one stepping mode".into()));
        }
        if let Some(bad) = self.steppings.iter().find(|n| Stepping::from_name(n).is_none()) {
            return Err(usage(format!("--steppings: unknown mode \"{bad}\"")));
        }
        if self.threads.is_empty() || self.threads.contains(&0) {
            return Err(usage("--threads: every thread count must be at least 1".into()));
        }
        if let Some(&t) = self.threads.iter().find(|&&t| t > 1024) {
            return Err(usage(format!("--threads: at most 1024, got {t}")));
        }
        if self.reps == 0 {
            return Err(usage("--reps: must be at least 1".into()));
        }
        if self.min_reps == 0 {
            return Err(usage("--min-reps: must be at least 1".into()));
        }
        if self.min_reps > self.reps {
            return Err(usage(format!("--min-reps ({}) must not exceed --reps ({})", self.min_reps, self.reps)));
        }
        if let Some(s) = self.max_seconds
            && !(s.is_finite() && s > 0.0)
        {
            return Err(usage(format!("--max-seconds: must be > 0, got {s}")));
        }
        if let Some(p) = &self.process {
            if !["ppm", "png", "exr"].contains(&p.format.as_str()) {
                return Err(usage(format!("--process: the output format is ppm, png or exr, got \"{}\"", p.format)));
            }
            if let Some(s) = self.scenes.iter().find(|s| s.file.is_none()) {
                return Err(usage(format!("--process: scene {} has no file to hand to `sphere render`", s.name)));
            }
        }
        Ok(())
    }

    /// Every configuration, scenes outermost, then sizes, threads,
    /// precisions, engines, culling modes and stepping modes (the order of
    /// the tables).
    pub fn configs(&self) -> Vec<(usize, Config)> {
        let mut out = Vec::new();
        for (i, s) in self.scenes.iter().enumerate() {
            let own = [(s.scene.settings.width, s.scene.settings.height)];
            let sizes: &[(u32, u32)] = if self.sizes.is_empty() { &own } else { &self.sizes };
            for &(width, height) in sizes {
                for &threads in &self.threads {
                    for &precision in &self.precisions {
                        for engine in &self.engines {
                            let culls = engine::by_name(engine).is_ok_and(|e| e.culls());
                            let cullings: Vec<&'static str> =
                                if culls { self.cullings.iter().map(|c| c.name()).collect() } else { vec!["-"] };
                            for culling in cullings {
                                let unculled = culling == "-" || culling == "off";
                                if unculled && self.max_objects_unculled.is_some_and(|m| s.scene.objects.len() > m) {
                                    continue;
                                }
                                for &stepping in &self.steppings {
                                    out.push((
                                        i,
                                        Config {
                                            scene: s.name.clone(),
                                            objects: s.scene.objects.len(),
                                            width,
                                            height,
                                            engine: engine.clone(),
                                            precision: precision.name(),
                                            threads,
                                            culling,
                                            stepping,
                                        },
                                    ));
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// Runs the plan; `event` hears of every render.
pub fn run(plan: &Plan, event: &mut dyn FnMut(Event)) -> Result<Report> {
    plan.check()?;
    let machine = Machine::detect();
    let configs = plan.configs();
    let render_one = |scene: usize, c: &Config| -> Result<(f64, Counters)> {
        let s = &plan.scenes[scene].scene;
        let mut settings = s.settings.clone();
        settings.width = c.width;
        settings.height = c.height;
        settings.stepping = Stepping::from_name(c.stepping).expect("checked by Plan::check");
        let options = RenderOptions {
            engine: c.engine.clone(),
            precision: Precision::from_name(c.precision).expect("a precision name"),
            threads: Some(c.threads),
            culling: Culling::from_name(c.culling).unwrap_or(Culling::DEFAULT),
            specialize: true,
        };
        match &plan.process {
            None => {
                let r = engine::render(s, &settings, &options, &|_| {})?;
                Ok((r.stats.wall_time.as_secs_f64(), r.stats.counters))
            }
            Some(p) => {
                let file = plan.scenes[scene].file.as_deref().expect("checked by Plan::check");
                time_process(p, file, c)
            }
        }
    };

    let mut rng = Rng::new(plan.seed);
    let mut order: Vec<usize> = (0..configs.len()).collect();
    let mut work = vec![Counters::default(); configs.len()];
    let mut have_work = vec![false; configs.len()];
    for _ in 0..plan.warmup {
        rng.shuffle(&mut order);
        for &i in &order {
            let (scene, c) = &configs[i];
            let (seconds, counters) = render_one(*scene, c)?;
            (work[i], have_work[i]) = (counters, true);
            event(Event::Warmup { config: c, seconds });
        }
    }

    let mut times: Vec<Vec<f64>> = vec![Vec::new(); configs.len()];
    let mut rounds = 0;
    for round in 0..plan.reps {
        let active = |i: &usize| {
            let t = &times[*i];
            t.len() < plan.min_reps || plan.max_seconds.is_none_or(|budget| t.iter().sum::<f64>() < budget)
        };
        let mut now: Vec<usize> = (0..configs.len()).filter(active).collect();
        if now.is_empty() {
            break;
        }
        rng.shuffle(&mut now);
        for i in now {
            let (scene, c) = &configs[i];
            let (seconds, counters) = render_one(*scene, c)?;
            if !have_work[i] {
                (work[i], have_work[i]) = (counters, true);
            }
            times[i].push(seconds);
            event(Event::Timed { round, config: c, seconds });
        }
        rounds = round + 1;
    }

    let results: Vec<ConfigResult> = configs
        .iter()
        .enumerate()
        .map(|(i, (_, c))| {
            let time = stats::median_ci(&times[i], LEVEL).expect("every configuration ran at least once");
            let baseline = (c.engine != "baseline")
                .then(|| configs.iter().position(|(_, b)| b.engine == "baseline" && same_but(b, c, "engine+culling")))
                .flatten();
            ConfigResult {
                config: c.clone(),
                times_s: times[i].clone(),
                time,
                mpixel_per_s: c.width as f64 * c.height as f64 / time.median / 1e6,
                vs_baseline: baseline.and_then(|b| paired_speedup(&times[b], &times[i])),
                work: work[i].into(),
            }
        })
        .collect();

    let mut ratios = Vec::new();
    for (i, (_, a)) in configs.iter().enumerate() {
        for (j, (_, b)) in configs.iter().enumerate() {
            let Some(factor) = one_factor_apart(plan, a, b) else { continue };
            if let Some(speedup) = paired_speedup(&times[i], &times[j]) {
                let p_value = stats::sign_test(&times[i], &times[j]);
                ratios.push(Ratio { factor, a: a.clone(), b: b.clone(), speedup, p_value });
            }
        }
    }

    // Engine steps first, then culling, stepping, precision, threads; per scene and size.
    let rank = |f: &str| ["engine", "culling", "stepping", "precision", "threads"].iter().position(|x| *x == f);
    let scene_rank = |name: &str| plan.scenes.iter().position(|s| s.name == name);
    ratios.sort_by_key(|r| (scene_rank(&r.a.scene), r.a.width, r.a.height, rank(r.factor)));

    let method = Method {
        reps: plan.reps,
        min_reps: plan.min_reps,
        max_seconds_per_config: plan.max_seconds,
        warmup: plan.warmup,
        order_seed: plan.seed,
        rounds,
        order: "interleaved: each round times every active configuration once, in an order shuffled per round",
        timing: match &plan.process {
            None => {
                "in-process: the render's wall time (threads, preparation, bands), without loading or writing".into()
            }
            Some(p) => format!(
                "whole process: `sphere render` from spawn to exit (load, render, write a .{}), as a user times it",
                p.format
            ),
        },
        interval: "distribution-free order-statistic interval of the median (binomial with p = 1/2)",
        ratio: "speed-up of b over a: median of t_a / t_b over the rounds both ran, with the same interval; \
                p_value: exact two-sided sign test of the paired times",
    };
    Ok(Report { machine, method, configs: results, ratios })
}

/// Runs `sphere render` for configuration `c` of the scene in `file` as a
/// child process and returns its time from spawn to exit, with the work
/// its `--stats-json` reports.
fn time_process(p: &Process, file: &std::path::Path, c: &Config) -> Result<(f64, Counters)> {
    let image = p.dir.join(format!("bench.{}", p.format));
    let stats = p.dir.join("bench-stats.json");
    let mut command = std::process::Command::new(&p.binary);
    command.arg("render").arg(file).arg("-o").arg(&image).arg("--stats-json").arg(&stats);
    command.args(["--size", &format!("{}x{}", c.width, c.height), "--engine", &c.engine]);
    command.args(["--precision", c.precision, "--threads", &c.threads.to_string(), "--stepping", c.stepping]);
    if c.culling != "-" {
        command.args(["--culling", c.culling]);
    }
    command.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
    let failed = |message: String| Error::Io { file: p.binary.display().to_string(), message };
    let start = std::time::Instant::now();
    let out = command.output().map_err(|e| failed(format!("cannot run: {e}")))?;
    let seconds = start.elapsed().as_secs_f64();
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        return Err(failed(format!("{} failed ({}): {}", c.label(), out.status, stderr.trim())));
    }
    let text = std::fs::read_to_string(&stats).map_err(|e| Error::io(&stats, &e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| failed(format!("unreadable --stats-json output: {e}")))?;
    let n = |key: &str| v[key].as_u64().unwrap_or(0);
    let counters = Counters {
        primary_rays: n("primary_rays"),
        shadow_rays: n("shadow_rays"),
        reflection_rays: n("reflection_rays"),
        steps: n("steps"),
        sdf_evals: n("sdf_evals"),
        flops: n("flops"),
        ..Counters::default()
    };
    let _ = std::fs::remove_file(&image);
    Ok((seconds, counters))
}

/// Whether `a` and `b` agree on everything but `factor` ("engine+culling"
/// for both: engines that do not cull have none).
fn same_but(a: &Config, b: &Config, factor: &str) -> bool {
    let free = |f: &str| factor.split('+').any(|x| x == f);
    a.scene == b.scene
        && (a.width, a.height) == (b.width, b.height)
        && (free("engine") || a.engine == b.engine)
        && (free("culling") || a.culling == b.culling)
        && (free("stepping") || a.stepping == b.stepping)
        && (free("precision") || a.precision == b.precision)
        && (free("threads") || a.threads == b.threads)
}

/// The factor in which `b` is the next step from `a`: a later engine in
/// the plan's order (at the plan's first culling mode), a later culling
/// mode, a later stepping mode, f32 after f64 (the plan's order), more
/// threads.
fn one_factor_apart(plan: &Plan, a: &Config, b: &Config) -> Option<&'static str> {
    let pos = |list: &[String], x: &str| list.iter().position(|e| e == x);
    let pos_str = |list: &[&str], x: &str| list.iter().position(|e| *e == x);
    let prec: Vec<String> = plan.precisions.iter().map(|p| p.name().to_string()).collect();
    let cull: Vec<String> = plan.cullings.iter().map(|c| c.name().to_string()).collect();
    let first_culling = |c: &Config| c.culling == "-" || pos(&cull, c.culling) == Some(0);
    if same_but(a, b, "engine+culling")
        && first_culling(a)
        && first_culling(b)
        && pos(&plan.engines, &a.engine) < pos(&plan.engines, &b.engine)
    {
        Some("engine")
    } else if same_but(a, b, "culling") && pos(&cull, a.culling) < pos(&cull, b.culling) {
        Some("culling")
    } else if same_but(a, b, "stepping") && pos_str(&plan.steppings, a.stepping) < pos_str(&plan.steppings, b.stepping)
    {
        Some("stepping")
    } else if same_but(a, b, "precision") && pos(&prec, a.precision) < pos(&prec, b.precision) {
        Some("precision")
    } else if same_but(a, b, "threads") && a.threads < b.threads {
        Some("threads")
    } else {
        None
    }
}

/// Median and interval of `a[r] / b[r]` over the rounds `r` both ran (the
/// speed-up of `b` over `a`). Rounds pair because both ran in each of them
/// and stop only at the end.
pub fn paired_speedup(a: &[f64], b: &[f64]) -> Option<Interval> {
    let ratios: Vec<f64> = a.iter().zip(b).map(|(x, y)| x / y).collect();
    stats::median_ci(&ratios, LEVEL)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Scene {
        Scene::from_json(
            r#"{"camera": {"fov": 40, "position": [0, 0, 0]},
                "pointlight": {"position": [0, 10, 0], "emission": [50, 50, 50]},
                "objects": [{"kind": "sphere", "position": [0, 0, 6], "params": {"radius": 1}}],
                "render": {"width": 8, "height": 4}}"#,
            "tiny",
        )
        .unwrap()
    }

    fn plan() -> Plan {
        Plan {
            scenes: vec![BenchScene { name: "tiny".into(), scene: tiny(), file: None }],
            sizes: vec![(8, 4), (6, 3)],
            engines: vec!["baseline".into(), "simd".into()],
            precisions: vec![Precision::F64, Precision::F32],
            threads: vec![1, 2],
            cullings: vec![Culling::Exact],
            steppings: vec![DEFAULT_STEPPING],
            max_objects_unculled: None,
            reps: 3,
            min_reps: 1,
            max_seconds: None,
            warmup: 1,
            seed: 1,
            process: None,
        }
    }

    #[test]
    fn paired_ratios_take_common_rounds() {
        let s = paired_speedup(&[4.0, 6.0, 8.0], &[1.0, 2.0]).unwrap();
        assert_eq!(s.n, 2);
        assert_eq!(s.median, 3.5);
        assert_eq!((s.low, s.high), (3.0, 4.0));
        assert_eq!(paired_speedup(&[], &[1.0]), None);
    }

    #[test]
    fn plan_checks_name_the_flag() {
        let err = |f: &dyn Fn(&mut Plan)| {
            let mut p = plan();
            f(&mut p);
            p.check().unwrap_err().to_string()
        };
        assert!(err(&|p| p.engines = vec!["warp".into()]).starts_with("--engines: unknown engine \"warp\""));
        assert!(err(&|p| p.threads = vec![1, 0]).starts_with("--threads"));
        assert!(err(&|p| p.cullings.clear()).starts_with("--cullings"));
        assert!(err(&|p| p.reps = 0).starts_with("--reps"));
        assert!(err(&|p| p.min_reps = 5).starts_with("--min-reps"));
        assert!(err(&|p| p.max_seconds = Some(-1.0)).starts_with("--max-seconds"));
        assert!(err(&|p| p.scenes.clear()).contains("nothing to benchmark"));
        assert!(parse_size("10x", "--sizes").unwrap_err().to_string().starts_with("--sizes: expected"));
        assert!(parse_size("0x5", "--sizes").unwrap_err().to_string().starts_with("--sizes: "));
        assert_eq!(parse_size("20X10", "--sizes").unwrap(), (20, 10));
    }

    #[test]
    fn runs_every_configuration_interleaved() {
        let mut p = plan();
        let mut log = Vec::new();
        let report = run(&p, &mut |e| {
            if let Event::Timed { round, config, .. } = e {
                log.push((round, config.label()));
            }
        })
        .unwrap();
        // 2 sizes x 2 threads x 2 precisions x 2 engines, 3 rounds.
        assert_eq!(report.configs.len(), 16);
        assert_eq!(log.len(), 48);
        // Interleaved: every configuration once per round, rounds in order.
        for round in 0..3 {
            let mut in_round: Vec<_> = log.iter().filter(|(r, _)| *r == round).map(|(_, l)| l.clone()).collect();
            assert_eq!(in_round.len(), 16);
            in_round.sort();
            in_round.dedup();
            assert_eq!(in_round.len(), 16);
        }
        assert!(log.windows(2).all(|w| w[0].0 <= w[1].0));
        // Shuffled: the rounds do not all run in the same order.
        let order = |r: usize| log.iter().filter(|(x, _)| *x == r).map(|(_, l)| l.clone()).collect::<Vec<_>>();
        assert!(order(0) != order(1) || order(1) != order(2));
        for c in &report.configs {
            assert_eq!(c.times_s.len(), 3);
            assert_eq!(c.work.primary_rays, c.config.width as u64 * c.config.height as u64);
            assert!(c.time.low <= c.time.median && c.time.median <= c.time.high);
            assert_eq!(c.vs_baseline.is_some(), c.config.engine == "simd");
        }
        // Per size: engine pairs 4, precision pairs 4, thread pairs 4.
        assert_eq!(report.ratios.len(), 2 * 12);
        assert!(report.ratios.iter().all(|r| r.speedup.n == 3));
        assert_eq!(report.method.rounds, 3);

        // A budget stops configurations after their minimum repetitions.
        p.max_seconds = Some(1e-9);
        p.min_reps = 2;
        p.reps = 5;
        p.warmup = 0;
        let report = run(&p, &mut |_| {}).unwrap();
        assert!(report.configs.iter().all(|c| c.times_s.len() == 2));
        assert_eq!(report.method.rounds, 2);
    }

    #[test]
    fn stepping_modes_multiply_every_engine_and_are_compared_in_order() {
        assert_eq!(DEFAULT_STEPPING, Stepping::default().name());
        let mut p = plan();
        p.sizes = vec![(8, 4)];
        p.threads = vec![1];
        p.precisions = vec![Precision::F64];
        p.steppings = vec!["floor", "relaxed", "naive"];
        p.warmup = 0;
        p.reps = 2;
        let report = run(&p, &mut |_| {}).unwrap();
        let cells: Vec<_> = report.configs.iter().map(|c| (c.config.engine.as_str(), c.config.stepping)).collect();
        assert_eq!(
            cells,
            [
                ("baseline", "floor"),
                ("baseline", "relaxed"),
                ("baseline", "naive"),
                ("simd", "floor"),
                ("simd", "relaxed"),
                ("simd", "naive")
            ]
        );
        // Each simd mode against the baseline in the same mode.
        assert!(report.configs[3..].iter().all(|c| c.vs_baseline.is_some()));
        let stepping: Vec<_> = report
            .ratios
            .iter()
            .filter(|r| r.factor == "stepping")
            .map(|r| (r.a.engine.as_str(), r.a.stepping, r.b.stepping))
            .collect();
        assert_eq!(stepping.len(), 6);
        assert!(
            stepping.contains(&("simd", "floor", "relaxed")) && stepping.contains(&("baseline", "relaxed", "naive"))
        );
        assert!(!stepping.iter().any(|(_, a, b)| (*a, *b) == ("relaxed", "floor")));
        let mut bad = plan();
        bad.steppings = vec!["sloppy"];
        assert!(bad.check().unwrap_err().to_string().starts_with("--steppings: unknown mode"));
    }

    #[test]
    fn culling_modes_multiply_only_the_engines_that_cull() {
        let mut p = plan();
        p.sizes = vec![(8, 4)];
        p.threads = vec![1];
        p.precisions = vec![Precision::F64];
        p.cullings = vec![Culling::Exact, Culling::Bounded, Culling::Off];
        p.warmup = 0;
        p.reps = 2;
        let report = run(&p, &mut |_| {}).unwrap();
        let cells: Vec<_> = report.configs.iter().map(|c| (c.config.engine.as_str(), c.config.culling)).collect();
        assert_eq!(cells, [("baseline", "-"), ("simd", "exact"), ("simd", "bounded"), ("simd", "off")]);
        // Every simd mode is compared with the baseline; the engine step is
        // taken at the first culling mode, and each later mode is a step
        // from each earlier one.
        assert!(report.configs[1..].iter().all(|c| c.vs_baseline.is_some()));
        let steps: Vec<_> = report.ratios.iter().map(|r| (r.factor, r.a.culling, r.b.culling)).collect();
        assert_eq!(
            steps,
            [
                ("engine", "-", "exact"),
                ("culling", "exact", "bounded"),
                ("culling", "exact", "off"),
                ("culling", "bounded", "off")
            ]
        );
        // Scenes with more objects than the cap are not run unculled.
        p.max_objects_unculled = Some(0);
        let cells: Vec<_> = p.configs().into_iter().map(|(_, c)| c.culling).collect();
        assert_eq!(cells, ["exact", "bounded"]);
    }
}
