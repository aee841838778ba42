//! `sphere bench` and `sphere generate` from the command line: tiny runs
//! whose shape (table, CSV, JSON, exit codes) is checked, never their speed.

use std::path::Path;
use std::process::{Command, Output};

fn sphere(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sphere")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

const TINY: &str = r#"{
  "camera": {"fov": 40, "position": [0, 0, 0]},
  "pointlight": {"position": [0, 10, 0], "emission": [50, 50, 50]},
  "objects": [{"kind": "sphere", "position": [0, 0, 6], "params": {"radius": 1}}],
  "render": {"width": 16, "height": 8}
}"#;

/// Splits one CSV line, honouring quotes.
fn csv_line(line: &str) -> Vec<String> {
    let (mut fields, mut cur, mut quoted, mut chars) = (Vec::new(), String::new(), false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    fields.push(cur);
    fields
}

#[test]
fn a_tiny_bench_writes_table_csv_and_json() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.json"), TINY).unwrap();
    let out = sphere(
        &[
            "bench",
            "tiny.json",
            "--per-kind",
            "1",
            "--sizes",
            "12x6,8x4",
            "--engines",
            "baseline,simd",
            "--threads",
            "1,2",
            "--reps",
            "2",
            "--csv",
            "out.csv",
            "--json",
            "out.json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    for key in ["machine: ", "simd path", "2 interleaved rounds", "median s", "gen-pk1-s96", "tiny", "12x6", "8x4"] {
        assert!(table.contains(key), "{key:?} missing in\n{table}");
    }
    assert!(table.contains("baseline -> simd"), "{table}");
    assert!(table.contains("t1 -> t2"), "{table}");
    // A ratio names the culling mode it was taken at.
    assert!(table.contains("simd f64 culling bounded: t1 -> t2"), "{table}");
    // Progress goes to stderr, one line per render (16 warm-ups, 32 timed).
    let progress = stderr(&out);
    assert_eq!(progress.lines().filter(|l| l.starts_with("warm-up")).count(), 16, "{progress}");
    assert_eq!(progress.lines().filter(|l| l.starts_with("round")).count(), 32, "{progress}");

    let csv = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    let rows: Vec<Vec<String>> = csv.lines().map(csv_line).collect();
    let header = &rows[0];
    assert_eq!(header, &sphere::bench::CSV_COLUMNS.map(String::from));
    // 2 scenes x 2 sizes x 2 threads x 2 engines.
    assert_eq!(rows.len(), 1 + 16);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in &rows[1..] {
        assert_eq!(row.len(), header.len(), "{row:?}");
        assert_eq!(row[col("reps")], "2");
        let median: f64 = row[col("median_s")].parse().unwrap();
        let (lo, hi): (f64, f64) = (row[col("ci_low_s")].parse().unwrap(), row[col("ci_high_s")].parse().unwrap());
        assert!(lo <= median && median <= hi && lo > 0.0, "{row:?}");
        let pixels: u64 = row[col("width")].parse::<u64>().unwrap() * row[col("height")].parse::<u64>().unwrap();
        assert_eq!(row[col("primary_rays")], pixels.to_string());
        let vs = &row[col("speedup_vs_baseline")];
        match row[col("engine")].as_str() {
            "baseline" => assert_eq!(vs, ""),
            _ => assert!(vs.parse::<f64>().unwrap() > 0.0, "{row:?}"),
        }
        // The default culling of the engine that culls; none for the others.
        let culling = if row[col("engine")] == "simd" { "bounded" } else { "-" };
        assert_eq!(row[col("culling")], culling, "{row:?}");
        assert!(!row[col("isa")].is_empty() && !row[col("date")].is_empty());
    }
    let objects: Vec<&str> = rows[1..].iter().map(|r| r[col("objects")].as_str()).collect();
    assert!(objects.contains(&"1") && objects.contains(&"6"), "{objects:?}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out.json")).unwrap()).unwrap();
    assert!(json["machine"]["cores"].as_u64().unwrap() >= 1);
    assert!(json["machine"]["isa"].is_string());
    assert_eq!(json["method"]["rounds"], 2);
    let configs = json["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 16);
    for c in configs {
        assert_eq!(c["times_s"].as_array().unwrap().len(), 2);
        assert!(c["time"]["median"].as_f64().unwrap() > 0.0);
        assert!(c["time"]["level"].is_number());
    }
    let ratios = json["ratios"].as_array().unwrap();
    // Per scene and size: baseline -> simd at t1 and t2, t1 -> t2 per engine.
    assert_eq!(ratios.len(), 4 * 4);
    assert!(ratios.iter().all(|r| r["speedup"]["n"] == 2));
    // Two rounds cannot show a difference: the sign test's p is at least 2/4.
    assert!(ratios.iter().all(|r| (0.5..=1.0).contains(&r["p_value"].as_f64().unwrap())), "{ratios:?}");
    assert!(table.contains("sign test p = "), "{table}");
}

/// `--process` times whole `sphere render` processes: the report says so,
/// the work is the children's (read from their `--stats-json`), generated
/// scenes are written out for them, and nothing is left behind.
#[test]
fn process_timing_runs_sphere_render_children() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.json"), TINY).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_sphere"))
        .args(["bench", "tiny.json", "--objects", "12", "--sizes", "12x6", "--engines", "baseline,simd"])
        .args(["--threads", "1", "--reps", "2", "--warmup", "0", "--process", "--json", "out.json"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out.json")).unwrap()).unwrap();
    let timing = json["method"]["timing"].as_str().unwrap();
    assert!(timing.starts_with("whole process") && timing.contains(".ppm"), "{timing}");
    let configs = json["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 4, "2 scenes x 2 engines");
    for c in configs {
        assert_eq!(c["work"]["primary_rays"], 12 * 6, "{c}");
        assert!(c["work"]["steps"].as_u64().unwrap() > 0, "{c}");
        assert!(c["times_s"].as_array().unwrap().iter().all(|t| t.as_f64().unwrap() > 0.0));
    }
    assert!(!std::env::temp_dir().join(format!("sphere-bench-{pid}")).exists(), "the children's folder is left");
    let mut left: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["out.json", "tiny.json"]);

    // In-process timing says what it is too.
    let out = sphere(
        &["bench", "tiny.json", "--engines", "simd", "--threads", "1", "--reps", "1", "--json", "in.json"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("in.json")).unwrap()).unwrap();
    assert!(json["method"]["timing"].as_str().unwrap().starts_with("in-process"));
}

#[test]
fn bad_bench_arguments_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.json"), TINY).unwrap();
    let refused = |args: &[&str], expected: &str| {
        let mut all = vec!["bench", "tiny.json", "-q"];
        all.extend_from_slice(args);
        let out = sphere(&all, dir.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: expected {expected:?} in {err:?}");
        assert!(!err.contains("panicked"), "{err}");
    };
    refused(&["--sizes", "12x"], "--sizes: expected WIDTHxHEIGHT");
    refused(&["--sizes", "0x4"], "--sizes: ");
    refused(&["--engines", "warp"], "--engines: unknown engine \"warp\"");
    refused(&["--threads", "0"], "--threads");
    refused(&["--reps", "0"], "--reps");
    refused(&["--reps", "2", "--min-reps", "3"], "--min-reps");
    refused(&["--max-seconds", "soon"], "--max-seconds");
    refused(&["--max-seconds=-1"], "--max-seconds: must be > 0");
    refused(&["--max-seconds", "0"], "--max-seconds: must be > 0");
    refused(&["--precisions", "f16"], "--precisions");
    refused(&["--cullings", "maybe"], "--cullings");
    refused(&["--max-objects-unculled", "many"], "--max-objects-unculled: expected a number");
    refused(&["--preset", "huge"], "--preset");
    refused(&["--per-kind", "0"], "--per-kind");
    refused(&["--objects", "2", "--kinds", "cube"], "--kinds: unknown kind \"cube\"");

    let out = sphere(&["bench"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("nothing to benchmark"), "{}", stderr(&out));
    // A missing output directory is refused before any render.
    let out = sphere(&["bench", "tiny.json", "-q", "--csv", "no/such/dir/x.csv"], dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("no/such/dir/x.csv"));
    assert!(!stderr(&out).contains("warm-up"));
}

#[test]
fn generate_writes_a_scene_that_renders() {
    let dir = tempfile::tempdir().unwrap();
    let out = sphere(&["generate", "--per-kind", "3", "--seed", "5", "-o", "g.json"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("18 objects"), "{}", stderr(&out));
    let again = sphere(&["generate", "--per-kind", "3", "--seed", "5", "-o", "h.json"], dir.path());
    assert!(again.status.success());
    let (g, h) = (std::fs::read(dir.path().join("g.json")).unwrap(), std::fs::read(dir.path().join("h.json")).unwrap());
    assert_eq!(g, h, "the same seed must give the same file");

    let info = sphere(&["info", "g.json"], dir.path());
    let text = String::from_utf8_lossy(&info.stdout);
    for key in ["objects: 18", "sphere: 3", "plane: 3", "box: 3", "torus: 3", "cone: 3", "octahedron: 3"] {
        assert!(text.contains(key), "{key:?} missing in {text}");
    }
    let render = sphere(&["render", "g.json", "--size", "24x12", "-o", "g.png"], dir.path());
    assert!(render.status.success(), "{}", stderr(&render));

    let out = sphere(&["generate", "--objects", "7", "--kinds", "sphere,box", "-o", "k.json"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let info = sphere(&["info", "k.json"], dir.path());
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(text.contains("objects: 7") && text.contains("sphere: 4") && text.contains("box: 3"), "{text}");

    for (args, expected) in [
        (&["generate", "-o", "x.json"][..], "--per-kind"),
        (&["generate", "--per-kind", "2", "--objects", "3", "-o", "x.json"][..], "cannot be used with"),
        (&["generate", "--objects", "0", "-o", "x.json"][..], "--objects: must be at least 1"),
    ] {
        let out = sphere(args, dir.path());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(expected), "{args:?}: {}", stderr(&out));
    }
}
