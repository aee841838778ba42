//! The command line as a user meets it: exit codes, one-line errors that
//! name the place in the input, and no output file after a failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SCENE: &str = r#"{
  "camera": {"fov": 40, "position": [0, 0, 0]},
  "pointlight": {"position": [0, 10, 0], "emission": [50, 50, 50]},
  "objects": [
    {"kind": "sphere", "position": [0, 0, 6], "color": [0.8, 0.2, 0.2], "params": {"radius": 1}},
    {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -1}}
  ],
  "render": {"width": 32, "height": 16}
}"#;

fn sphere(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sphere")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Files in `dir` other than the scene files the test wrote.
fn outputs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".json"))
        .collect();
    v.sort();
    v
}

/// Runs a render that must fail as bad input: exit code 2, one line on
/// stderr containing `expected`, and nothing written.
fn assert_refused(scene_text: &str, extra: &[&str], expected: &str) {
    assert_refused_writing("out.png", scene_text, extra, expected)
}

/// [`assert_refused`] of a render to `output`.
fn assert_refused_writing(output: &str, scene_text: &str, extra: &[&str], expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "bad.json", scene_text);
    let mut args = vec!["render", "bad.json", "-o", output];
    args.extend_from_slice(extra);
    let out = sphere(&args, dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "not one line: {stderr}");
    assert!(stderr.contains(expected), "expected {expected:?} in {stderr:?}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(outputs(dir.path()), Vec::<String>::new(), "a failed render left files behind");
}

#[test]
fn renders_each_format_and_the_default_name() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    for name in ["a.png", "a.exr", "a.ppm"] {
        let out = sphere(&["render", "tiny.json", "-o", name], dir.path());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let out = sphere(&["render", "tiny.json"], dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(outputs(dir.path()), ["a.exr", "a.png", "a.ppm", "tiny.png"]);
    let ppm = std::fs::read(dir.path().join("a.ppm")).unwrap();
    assert!(ppm.starts_with(b"P6\n32 16\n255\n"));
    assert_eq!(ppm.len(), "P6\n32 16\n255\n".len() + 32 * 16 * 3);
}

#[test]
fn stats_report_the_work() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let out =
        sphere(&["render", "tiny.json", "-o", "s.png", "--stats", "--threads", "1", "--size", "20x10"], dir.path());
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for key in [
        "wall time:",
        "(1 threads)",
        "rays: ",
        "primary 200",
        "march steps:",
        "sdf evaluations:",
        "pixels at step limit: 0 of 200",
    ] {
        assert!(text.contains(key), "{key:?} missing in {text}");
    }
}

/// `--stats-json` writes the figures of `--stats` as JSON (to a file or to
/// standard output with `-`), and they are the same render's.
#[test]
fn stats_json_has_the_figures_of_stats() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let args = ["render", "tiny.json", "-o", "s.png", "--threads", "1", "--size", "20x10", "--precision", "f32"];
    let out = sphere(&[&args[..], &["--stats-json", "s.json", "--stats"]].concat(), dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(v["primary_rays"], 200);
    assert_eq!(v["pixels"], 200);
    assert_eq!(v["threads"], 1);
    assert_eq!(v["precision"], "f32");
    assert_eq!(v["settings"]["width"], 20);
    let (wall, prepare) = (v["wall_time"].as_f64().unwrap(), v["prepare_time"].as_f64().unwrap());
    assert!(wall > 0.0 && (0.0..=wall).contains(&prepare), "prepare {prepare} s of the render's {wall} s");
    assert!(v["load_time"].as_f64().unwrap() > 0.0 && v["write_time"].as_f64().unwrap() >= 0.0);
    assert!(text.contains("of it preparing the scene") && text.contains("loading the scene: "), "{text}");
    let steps = v["steps"].as_u64().unwrap();
    assert!(steps > 0 && text.contains(&format!("march steps: {steps} ")), "{steps} vs {text}");
    let evals = v["sdf_evals"].as_u64().unwrap();
    assert!(text.contains(&format!("sdf evaluations: {evals} ")), "{evals} vs {text}");
    // The packets by kind of march: camera marches start with one lane per
    // camera ray, and the kinds' steps are all the steps.
    let kinds = &v["occupancy"];
    assert_eq!(kinds["camera"]["started"], 200, "{kinds}");
    let by_kind: u64 = ["camera", "shadow", "reflection"].iter().map(|k| kinds[k]["steps"].as_u64().unwrap()).sum();
    assert_eq!(by_kind, steps, "{kinds}");
    assert!(text.contains("packet lanes by march: camera "), "{text}");
    let out = sphere(&[&args[..], &["--stats-json", "-"]].concat(), dir.path());
    let v2: serde_json::Value = serde_json::from_slice(&out.stdout).expect("standard output is the JSON alone");
    assert_eq!(v2["steps"], v["steps"]);
}

/// `info --json` and `engines --json`: the machine-readable forms.
#[test]
fn info_and_engines_as_json() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let out = sphere(&["info", "--json", "tiny.json"], dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["objects"], 2);
    assert_eq!(v["kinds"]["sphere"], 1);
    assert_eq!(v["kinds"]["plane"], 1);
    assert_eq!(v["kinds"]["torus"], 0);
    assert_eq!(v["unbounded_planes"], 1);
    assert_eq!(v["bounds"]["min"], serde_json::json!([-1.0, -1.0, 5.0]));
    assert_eq!(v["settings"]["width"], 32);
    assert_eq!(v["settings"]["shadows"], "hard");
    let out = sphere(&["engines", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v.as_array().unwrap().iter().map(|e| e["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["simd", "baseline", "algorithmic"]);
    assert_eq!(v[0]["culls"], true);
}

#[test]
fn info_describes_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let out = sphere(&["info", "tiny.json"], dir.path());
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for key in [
        "objects: 2",
        "sphere: 1",
        "plane: 1",
        "lights: 1",
        "hard shadows",
        "bounds",
        "shape kinds evaluated: sphere, plane (",
        "rotation skipped (identity): 2 of 2 objects",
        "planes in the cheap form (unrotated, a coordinate axis for normal: one coordinate less the displacement): 1 of 1",
        "reflection rays: none",
        "shadow rays: only toward lights in front",
        "culling (default bounded): 1 bounding balls in a hierarchy, 1 half-spaces (planes) tested one by one",
        "segments end at the first of 1 planes around the camera",
    ] {
        assert!(text.contains(key), "{key:?} missing in {text}");
    }
    // A rotated, reflective object changes what is left out.
    let rotated = SCENE.replace(
        r#""params": {"radius": 1}}"#,
        r#""params": {"radius": 1}, "rotation": [0, 30, 0], "reflection": 0.5}"#,
    );
    write(dir.path(), "rotated.json", &rotated);
    let text = String::from_utf8_lossy(&sphere(&["info", "rotated.json"], dir.path()).stdout).into_owned();
    for key in ["rotation skipped (identity): 1 of 2 objects", "reflection rays: only from the 1 reflective objects"] {
        assert!(text.contains(key), "{key:?} missing in {text}");
    }
    // Many planes go into a tree, and at most 32 of them are walls.
    assert!(sphere(&["generate", "--objects", "300", "-o", "many.json"], dir.path()).status.success());
    let text = String::from_utf8_lossy(&sphere(&["info", "many.json"], dir.path()).stdout).into_owned();
    assert!(text.contains("50 half-spaces (planes) in a tree of groups"), "no plane tree in {text}");
    let walls: usize = text
        .split("segments end at the first of ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no walls in {text}"));
    // The floor, the back wall and some of the hidden planes; never all 50.
    assert!((2..=32).contains(&walls), "{walls} walls");
}

#[test]
fn malformed_json() {
    assert_refused("{\"camera\": ", &[], "bad.json:1:");
}

#[test]
fn unknown_kind() {
    assert_refused(&SCENE.replace("\"plane\"", "\"plain\""), &[], "bad.json: objects[1].kind: unknown kind \"plain\"");
}

#[test]
fn missing_field() {
    assert_refused(
        &SCENE.replace("\"radius\": 1", ""),
        &[],
        "bad.json: objects[0].params.radius: missing required field",
    );
}

#[test]
fn suspicious_extra_field() {
    assert_refused(
        &SCENE.replace("\"radius\": 1", "\"radius\": 1, \"raduis\": 2"),
        &[],
        "objects[0].params.raduis: unknown field",
    );
}

#[test]
fn non_finite_number() {
    assert_refused(&SCENE.replace("\"radius\": 1", "\"radius\": 1e400"), &[], "bad.json:5:");
}

#[test]
fn negative_radius() {
    assert_refused(
        &SCENE.replace("\"radius\": 1", "\"radius\": -1"),
        &[],
        "bad.json: objects[0].params.radius: must be > 0, got -1",
    );
}

#[test]
fn zero_normal() {
    assert_refused(
        &SCENE.replace("[0, 1, 0]", "[0, 0, 0]"),
        &[],
        "objects[1].params.normal: must not be the zero vector",
    );
}

/// Finite numbers whose squares the chosen precision cannot hold (a
/// distance, a falloff) are refused with the JSON path and the limit, not
/// rendered as a silently empty or unlit image; f64 takes what f32 refuses.
#[test]
fn magnitudes_the_precision_cannot_square_are_refused() {
    let f32 = ["--precision", "f32"];
    let cases = [
        (("[0, 0, 0]}", "[0, 0, 2e19]}"), "bad.json: camera.position: a magnitude of 2e19 is beyond ±1e18"),
        (("[0, 10, 0]", "[0, -3e18, 0]"), "bad.json: pointlight.position: a magnitude of 3e18 is beyond ±1e18"),
        (("[50, 50, 50]", "[5e18, 0, 0]"), "bad.json: pointlight.emission: a magnitude of 5e18"),
        (("[0, 0, 6]", "[0, 0, 6e18]"), "bad.json: objects[0].position: a magnitude of 6e18"),
        (("\"radius\": 1", "\"radius\": 2e18"), "bad.json: objects[0].params: a magnitude of 2e18"),
        (("\"displacement\": -1", "\"displacement\": -4e18"), "bad.json: objects[1].params: a magnitude of 4e18"),
        (("\"height\": 16", "\"height\": 16, \"max_distance\": 1e19"), "bad.json: render.max_distance: a magnitude"),
    ];
    for ((from, to), expected) in cases {
        assert!(SCENE.contains(from), "{from}");
        let text = SCENE.replacen(from, to, 1);
        assert_refused(&text, &f32, expected);
        assert_refused(&text, &f32, "render with --precision f64 (which takes up to ±1e150)");
        // The same scene in f64 renders.
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "ok.json", &text);
        let out = sphere(&["render", "ok.json", "-o", "ok.png"], dir.path());
        assert!(out.status.success(), "{expected}: {}", String::from_utf8_lossy(&out.stderr));
    }
    assert_refused(
        &SCENE.replace("\"radius\": 1", "\"radius\": 1e200"),
        &[],
        "bad.json: objects[0].params: a magnitude of 1e200 is beyond ±1e150, the largest whose squares f64 \
         arithmetic holds (distances and falloffs would overflow to infinity); scale the scene down",
    );
    let listed = SCENE.replace("\"pointlight\": {", "\"pointlights\": [{").replace("50]},", "50]}],");
    assert_refused(&listed.replace("[0, 10, 0]", "[0, 1e151, 0]"), &[], "pointlights[0].position: a magnitude");
}

#[test]
fn zero_and_absurd_resolutions() {
    assert_refused(&SCENE.replace("\"width\": 32", "\"width\": 0"), &[], "render.width: must be in 1..=32768, got 0");
    assert_refused(SCENE, &["--size", "0x10"], "--size: width must be in 1..=32768, got 0");
    assert_refused(SCENE, &["--size", "100000x10"], "--size: width must be in 1..=32768");
    // Within the per-side limit, but a whole film (EXR) of it is far more
    // than this machine's memory (a PNG holds a few rows at any size).
    assert_refused_writing("big.exr", SCENE, &["--size", "32768x32768"], "more than the");
    assert_refused(SCENE, &["--size", "big"], "--size: expected WIDTHxHEIGHT");
}

#[test]
fn bad_flags() {
    assert_refused(SCENE, &["--engine", "warp"], "unknown engine \"warp\"");
    assert_refused(SCENE, &["--spp", "0"], "--spp: must be in 1..=64");
    assert_refused(SCENE, &["--threads", "0"], "--threads must be at least 1");
    assert_refused(SCENE, &["--epsilon", "NaN"], "--epsilon: must be in (0, 1)");
    assert_refused(SCENE, &["--soft-k", "4"], "--soft-k only applies with soft shadows");
}

#[test]
fn unknown_output_format_is_refused_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let out = sphere(&["render", "tiny.json", "-o", "out.jpg"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown output format"));
    assert!(outputs(dir.path()).is_empty());
}

#[test]
fn missing_scene_file_and_unwritable_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = sphere(&["render", "nope.json", "-o", "o.png"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: nope.json: "));
    write(dir.path(), "tiny.json", SCENE);
    let out = sphere(&["render", "tiny.json", "-o", "no/such/dir/o.png"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(outputs(dir.path()).is_empty());
}

/// Issue 22: an output that cannot be written is refused before the render,
/// not after it. The render asked for here would take many seconds; the
/// refusal names the folder, and no "wrote" line or temporary file appears.
#[test]
fn outputs_are_checked_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tiny.json", SCENE);
    let big = ["--size", "4000x2000", "--spp", "3"];
    for (args, expected) in [
        (vec!["-o", "missing/dir/x.png"], "missing/dir/x.png: the folder missing/dir does not exist"),
        (vec!["-o", "x.png", "--stats-json", "nowhere/s.json"], "nowhere/s.json: the folder nowhere does not exist"),
        (vec!["-o", "."], "unknown output format"),
    ] {
        let mut all = vec!["render", "tiny.json"];
        all.extend(big);
        all.extend(args.iter().copied());
        let out = sphere(&all, dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{all:?}: {err}");
        assert!(err.contains(expected) && !err.contains("wrote"), "{all:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    std::fs::create_dir(dir.path().join("d.png")).unwrap();
    let out = sphere(&["render", "tiny.json", "-o", "d.png"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("d.png: is a folder, not a file name"));
    assert_eq!(outputs(dir.path()), ["d.png"]);
}

/// A scene file that is not UTF-8 is malformed input (exit 2, like any other),
/// not a file that cannot be read.
#[test]
fn a_scene_that_is_not_utf8_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("latin1.json"), b"{\"camera\": \"caf\xe9\"}").unwrap();
    let out = sphere(&["render", "latin1.json", "-o", "o.png"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim(), "error: latin1.json: not UTF-8 text (a scene file is JSON)");
    assert!(outputs(dir.path()).is_empty());
}

/// A PNG or PPM of any size renders in 4 bytes a pixel of address space
/// (`ulimit -v` on the process), a tenth of what the whole film would take:
/// the rows are tone-mapped and encoded as bands finish. The EXR of the
/// same render, which holds the whole film, cannot start under that limit
/// (so the limit does bind) and leaves no file.
#[cfg(target_os = "linux")]
#[test]
fn png_and_ppm_of_any_size_fit_in_four_bytes_a_pixel() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.json", SCENE);
    let (w, h) = (3840_u64, 2160_u64);
    let ceiling_kib = 4 * w * h / 1024;
    let limited = |output: &str| {
        let script = format!(
            "ulimit -v {ceiling_kib} && exec \"$0\" render s.json --size {w}x{h} --threads 2 --shadows none -o {output}"
        );
        Command::new("sh")
            .args(["-c", &script, env!("CARGO_BIN_EXE_sphere")])
            .current_dir(dir.path())
            .output()
            .expect("sh runs")
    };
    for name in ["big.png", "big.ppm"] {
        let out = limited(name);
        assert!(out.status.success(), "{name} under {ceiling_kib} KiB: {}", String::from_utf8_lossy(&out.stderr));
    }
    let png = image::open(dir.path().join("big.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (w as u32, h as u32));
    let ppm = std::fs::read(dir.path().join("big.ppm")).unwrap();
    let header = format!("P6\n{w} {h}\n255\n");
    assert_eq!(&ppm[..header.len()], header.as_bytes());
    assert!(ppm[header.len()..] == *png.as_raw(), "the PPM and the PNG hold the same pixels");
    let out = limited("big.exr");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "a whole film of {w}x{h} under {ceiling_kib} KiB: {stderr}");
    assert!(stderr.contains("cannot allocate the whole film"), "{stderr}");
    assert_eq!(outputs(dir.path()), ["big.png", "big.ppm"]);
}

/// A bug (here a panic inside a band, which `SPHERE_TEST_PANIC_AT_ROW`
/// stands in for) is said to be one on the first line, exits 101, ends
/// (the other bands and the writer of a streamed PNG/PPM do not wait for
/// the lost rows) and leaves no file, not even the temporary one.
#[test]
fn a_panic_is_an_internal_error_that_ends_the_process_and_leaves_no_file() {
    let tall = SCENE.replace("\"width\": 32, \"height\": 16", "\"width\": 32, \"height\": 512");
    for (output, threads) in [("out.png", "2"), ("out.ppm", "1"), ("out.png", "3"), ("out.exr", "2")] {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "s.json", &tall);
        let mut child = Command::new(env!("CARGO_BIN_EXE_sphere"))
            .args(["render", "s.json", "-o", output, "--threads", threads])
            .env("SPHERE_TEST_PANIC_AT_ROW", "1")
            .current_dir(dir.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Read as it comes: a backtrace can be more than a pipe holds.
        let mut pipe = child.stderr.take().unwrap();
        let reader = std::thread::spawn(move || {
            let mut text = String::new();
            std::io::Read::read_to_string(&mut pipe, &mut text).unwrap();
            text
        });
        let start = std::time::Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > std::time::Duration::from_secs(60) {
                let _ = child.kill();
                panic!("{output}, {threads} threads: still running 60 s after a panic in a band");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let stderr = reader.join().unwrap();
        assert_eq!(status.code(), Some(101), "{output}: {stderr}");
        assert!(
            stderr.starts_with("error: internal error (a bug in sphere; please report it with what follows)\n"),
            "{output}: {stderr}"
        );
        assert_eq!(stderr.matches("internal error").count(), 1, "said once: {stderr}");
        // The bands in flight meet the bug; the others are not started.
        let panics = stderr.matches("a panic for the tests").count();
        assert!((1..=threads.parse().unwrap()).contains(&panics), "{output}: {panics} panics: {stderr}");
        assert_eq!(outputs(dir.path()), Vec::<String>::new(), "{output}: a panicked render left files behind");
    }
}
