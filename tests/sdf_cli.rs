//! `sphere sdf` as the Python tools call it: points in, the real SDF out.

use std::io::Write;
use std::process::{Command, Stdio};

const SCENE: &str = r#"{
  "camera": {"fov": 40, "position": [0, 0, 0]},
  "pointlights": [],
  "objects": [
    {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -1}},
    {"kind": "torus", "position": [0, 0, 5], "rotation": [30, 0, 0], "params": {"r1": 2, "r2": 0.5}}
  ]
}"#;

fn sdf(args: &[&str], stdin: &[u8]) -> (Option<i32>, Vec<u8>, String) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.json");
    std::fs::write(&scene, SCENE).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sphere"))
        .arg("sdf")
        .arg(&scene)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A child that refuses its arguments exits without reading its input:
    // the pipe may then be closed before everything is written.
    match child.stdin.take().unwrap().write_all(stdin) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => panic!("writing to sphere sdf: {e}"),
        _ => {}
    }
    let out = child.wait_with_output().unwrap();
    (out.status.code(), out.stdout, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn csv_points_from_stdin() {
    let (code, out, err) = sdf(&["--object", "0"], b"0 0 0\n3,-4,1\n");
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(String::from_utf8(out).unwrap(), "1.0\n-3.0\n");
}

#[test]
fn raw_f64_with_the_rotation_convention() {
    // Rotated 30° about x, the ring tilts one way in course (W = Rx(30)) and the other in
    // sphere (W = Rx(−30)): the point of the tube's centre line above the centre's far side
    // in one convention, (0, ±1, 5 + √3), is the other's mirror image, 1.5 from the
    // other ring's tube (a shape the same in both conventions could not fail this).
    let z = 5.0 + 3f64.sqrt();
    let raw: Vec<u8> = [0.0f64, 1.0, z, 0.0, -1.0, z].iter().flat_map(|v| v.to_le_bytes()).collect();
    for (convention, centre_line) in [("course", 0), ("sphere", 1)] {
        let (code, out, err) = sdf(&["--object", "1", "--format", "f64", "--rotation-convention", convention], &raw);
        assert_eq!(code, Some(0), "{err}");
        let d: Vec<f64> = out.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        assert!((d[centre_line] + 0.5).abs() < 1e-12, "{convention}: {d:?}");
        assert!((d[1 - centre_line] - 1.5).abs() < 1e-12, "{convention}: {d:?}");
    }
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let (code, out, err) = sdf(&["--object", "5"], b"0 0 0\n");
    assert_eq!(code, Some(2));
    assert!(out.is_empty());
    assert_eq!(err.trim_end(), "error: --object: the scene has 2 objects (0..=1), got 5");
    let (code, _, err) = sdf(&["--object", "0"], b"1 2\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("line 1: expected 3 numbers"), "{err}");
}
