//! A benchmark [`Report`] as a table for people, and as CSV (one row per
//! configuration, machine columns repeated so files from several machines
//! concatenate); the JSON is the report serialised as it is.

use super::{Config, Interval, LEVEL, Ratio, Report};
use std::fmt::Write;

/// The CSV header, in order.
pub const CSV_COLUMNS: [&str; 33] = [
    "scene",
    "objects",
    "width",
    "height",
    "engine",
    "precision",
    "threads",
    "culling",
    "stepping",
    "reps",
    "median_s",
    "ci_low_s",
    "ci_high_s",
    "ci_level",
    "min_s",
    "max_s",
    "mpixel_per_s",
    "speedup_vs_baseline",
    "speedup_ci_low",
    "speedup_ci_high",
    "speedup_pairs",
    "primary_rays",
    "shadow_rays",
    "reflection_rays",
    "steps",
    "sdf_evals",
    "flops",
    "cpu",
    "cores",
    "cpu_mhz",
    "isa",
    "git_sha",
    "date",
];

/// Seconds with about four significant digits.
fn secs(x: f64) -> String {
    if x >= 100.0 {
        format!("{x:.1}")
    } else if x >= 10.0 {
        format!("{x:.2}")
    } else if x >= 1.0 {
        format!("{x:.3}")
    } else if x >= 0.001 {
        format!("{x:.4}")
    } else {
        format!("{x:.2e}")
    }
}

fn ratio(x: f64) -> String {
    if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.2}")
    }
}

/// `[low, high]`, with the real coverage when it falls short of the level.
fn interval(i: &Interval, fmt: fn(f64) -> String) -> String {
    let short = if i.level < LEVEL - 1e-12 { format!(" ({:.0}%)", 100.0 * i.level) } else { String::new() };
    format!("[{}, {}]{short}", fmt(i.low), fmt(i.high))
}

fn size(c: &Config) -> String {
    format!("{}x{}", c.width, c.height)
}

/// The report as text: the machine, the method, one line per
/// configuration, then the paired speed-ups.
pub fn to_table(report: &Report) -> String {
    let mut out = String::new();
    let m = &report.method;
    let _ = writeln!(out, "machine: {}", report.machine.summary());
    let budget = m.max_seconds_per_config.map(|s| format!(", budget {s} s per configuration")).unwrap_or_default();
    let _ = writeln!(
        out,
        "method: {} interleaved rounds (shuffled, seed {}), {} warm-up(s), up to {} reps (at least {}){budget}; \
         median and its 95% interval",
        m.rounds, m.order_seed, m.warmup, m.reps, m.min_reps
    );
    let _ = writeln!(out);

    let scene_w = report.configs.iter().map(|c| c.config.scene.len()).max().unwrap_or(5).max(5);
    let header = format!(
        "{:<scene_w$}  {:>9}  {:<11}  {:<4}  {:>3}  {:<7}  {:<8}  {:>4}  {:>10}  {:<24}  {:>9}  {}",
        "scene",
        "size",
        "engine",
        "prec",
        "thr",
        "culling",
        "stepping",
        "reps",
        "median s",
        "95% CI (s)",
        "Mpixel/s",
        "vs baseline [95% CI]"
    );
    let _ = writeln!(out, "{header}");
    let _ = writeln!(out, "{}", "-".repeat(header.len() + 8));
    for r in &report.configs {
        let c = &r.config;
        let vs = match &r.vs_baseline {
            Some(s) => format!("{}x {}", ratio(s.median), interval(s, ratio)),
            None if c.engine == "baseline" => "1".into(),
            None => "-".into(),
        };
        let _ = writeln!(
            out,
            "{:<scene_w$}  {:>9}  {:<11}  {:<4}  {:>3}  {:<7}  {:<8}  {:>4}  {:>10}  {:<24}  {:>9.3}  {vs}",
            c.scene,
            size(c),
            c.engine,
            c.precision,
            c.threads,
            c.culling,
            c.stepping,
            r.times_s.len(),
            secs(r.time.median),
            interval(&r.time, secs),
            r.mpixel_per_s,
        );
    }
    if !report.ratios.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(out, "paired speed-ups of B over A (median of per-round t_A / t_B) [95% CI]:");
        for r in &report.ratios {
            let _ = writeln!(out, "  {}", ratio_line(r));
        }
    }
    out
}

fn ratio_line(r: &Ratio) -> String {
    let (a, b) = (&r.a, &r.b);
    // The culling mode both share, where the engine has one.
    let culling =
        if a.culling == "-" || r.factor == "culling" { String::new() } else { format!(" culling {}", a.culling) };
    // And the stepping mode, unless it is the default or the factor.
    let stepping = if r.factor == "stepping" || a.stepping == super::DEFAULT_STEPPING {
        String::new()
    } else {
        format!(" stepping {}", a.stepping)
    };
    let (fixed, from, to) = match r.factor {
        "engine" => (format!("{} t{}{stepping}", a.precision, a.threads), a.engine.clone(), b.engine.clone()),
        "precision" => (
            format!("{} t{}{culling}{stepping}", a.engine, a.threads),
            a.precision.to_string(),
            b.precision.to_string(),
        ),
        "culling" => (
            format!("{} {} t{}{stepping}", a.engine, a.precision, a.threads),
            format!("culling {}", a.culling),
            format!("culling {}", b.culling),
        ),
        "stepping" => (
            format!("{} {} t{}{culling}", a.engine, a.precision, a.threads),
            format!("stepping {}", a.stepping),
            format!("stepping {}", b.stepping),
        ),
        _ => (
            format!("{} {}{culling}{stepping}", a.engine, a.precision),
            format!("t{}", a.threads),
            format!("t{}", b.threads),
        ),
    };
    let s = &r.speedup;
    format!(
        "{} {} {fixed}: {from} -> {to}  {}x {}  ({} pairs, sign test p = {})",
        a.scene,
        size(a),
        ratio(s.median),
        interval(s, ratio),
        s.n,
        p_value(r.p_value)
    )
}

/// A p-value to two digits (`0.11`, `3.9e-3`, `1`).
fn p_value(p: f64) -> String {
    if p >= 0.995 {
        "1".into()
    } else if p >= 0.01 {
        format!("{p:.2}")
    } else {
        format!("{p:.1e}")
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// One header line and one line per configuration; empty cells where a
/// value does not apply (the baseline's own speed-up).
pub fn to_csv(report: &Report) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    let m = &report.machine;
    for r in &report.configs {
        let c = &r.config;
        let t = &r.time;
        let (min, max) = r.times_s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let vs = |f: fn(&Interval) -> String| r.vs_baseline.as_ref().map(f).unwrap_or_default();
        let git = match (&m.git_sha, m.git_dirty) {
            (Some(s), Some(true)) => format!("{s}+dirty"),
            (Some(s), _) => s.clone(),
            _ => String::new(),
        };
        let w = &r.work;
        let fields: [String; 33] = [
            c.scene.clone(),
            c.objects.to_string(),
            c.width.to_string(),
            c.height.to_string(),
            c.engine.clone(),
            c.precision.to_string(),
            c.threads.to_string(),
            c.culling.to_string(),
            c.stepping.to_string(),
            r.times_s.len().to_string(),
            format!("{:e}", t.median),
            format!("{:e}", t.low),
            format!("{:e}", t.high),
            format!("{:.4}", t.level),
            format!("{min:e}"),
            format!("{max:e}"),
            format!("{:.6}", r.mpixel_per_s),
            vs(|s| format!("{:.6}", s.median)),
            vs(|s| format!("{:.6}", s.low)),
            vs(|s| format!("{:.6}", s.high)),
            vs(|s| s.n.to_string()),
            w.primary_rays.to_string(),
            w.shadow_rays.to_string(),
            w.reflection_rays.to_string(),
            w.steps.to_string(),
            w.sdf_evals.to_string(),
            w.flops.to_string(),
            m.cpu.clone(),
            m.cores.to_string(),
            m.cpu_mhz.map(|x| format!("{x:.0}")).unwrap_or_default(),
            m.isa.clone(),
            git,
            m.date.clone(),
        ];
        out.push_str(&fields.iter().map(|f| csv_field(f)).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(secs(46.123), "46.12");
        assert_eq!(secs(0.01234), "0.0123");
        assert_eq!(secs(0.0001234), "1.23e-4");
        assert_eq!(ratio(327.4), "327");
        assert_eq!(ratio(1.234), "1.23");
        let i = Interval { median: 2.0, low: 1.0, high: 3.0, level: 0.9375, n: 5 };
        assert_eq!(interval(&i, ratio), "[1.00, 3.00] (94%)");
        let i = Interval { level: 0.97, ..i };
        assert_eq!(interval(&i, ratio), "[1.00, 3.00]");
        assert_eq!(csv_field("AMD EPYC, 2 cores"), "\"AMD EPYC, 2 cores\"");
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
    }
}
