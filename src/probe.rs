//! Probing one object's signed distance at many points: what `sphere sdf`
//! runs, so that checks written outside Rust (`tools/sphere-tools sdfcheck`,
//! which compares with distances to independent meshes) call the real SDF
//! code, placement and rotation convention included.
//!
//! Points and distances travel in one of two formats:
//! - `csv`: one point per line, three numbers separated by commas and/or
//!   white space; empty lines and lines starting with `#` are skipped. The
//!   output is one distance per line in the shortest decimal form that reads
//!   back to the same `f64`.
//! - `f64`: raw little-endian `f64` triples (24 bytes a point) in, one raw
//!   little-endian `f64` (8 bytes) a point out.

use crate::error::{Error, Result};
use crate::instance::Instance;
use crate::rotation::RotationConvention;
use crate::scene::Scene;
use crate::sdf::Shape;
use crate::vector::Vec3;
use std::fmt::Write as _;

/// How points are read and distances written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointFormat {
    Csv,
    F64,
}

impl PointFormat {
    pub const NAMES: [&'static str; 2] = ["csv", "f64"];

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "csv" => Some(PointFormat::Csv),
            "f64" => Some(PointFormat::F64),
            _ => None,
        }
    }
}

fn bad_input(message: String) -> Error {
    Error::Usage { message: format!("sdf input: {message}") }
}

/// Object `index` of `scene`, placed in the world by `convention`.
pub fn object(scene: &Scene, index: usize, convention: RotationConvention) -> Result<Instance<Shape>> {
    let n = scene.objects.len();
    let object = scene.objects.get(index).ok_or_else(|| Error::Usage {
        message: format!("--object: the scene has {n} objects (0..={}), got {index}", n as i64 - 1),
    })?;
    Ok(Instance::new(object.shape.clone(), object, convention))
}

/// The points encoded in `input`.
pub fn read_points(input: &[u8], format: PointFormat) -> Result<Vec<[f64; 3]>> {
    match format {
        PointFormat::F64 => {
            if !input.len().is_multiple_of(24) {
                return Err(bad_input(format!(
                    "{} bytes is not a whole number of f64 triples (24 bytes each)",
                    input.len()
                )));
            }
            Ok(input
                .chunks_exact(24)
                .map(|c| std::array::from_fn(|k| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"))))
                .collect())
        }
        PointFormat::Csv => {
            let text = std::str::from_utf8(input).map_err(|e| bad_input(format!("not UTF-8 text: {e}")))?;
            let mut points = Vec::new();
            for (i, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let fields: Vec<&str> =
                    line.split(|c: char| c == ',' || c.is_whitespace()).filter(|f| !f.is_empty()).collect();
                if fields.len() != 3 {
                    return Err(bad_input(format!("line {}: expected 3 numbers, got {:?}", i + 1, line)));
                }
                let mut p = [0.0; 3];
                for (k, f) in fields.iter().enumerate() {
                    p[k] = f.parse().map_err(|_| bad_input(format!("line {}: not a number: {f:?}", i + 1)))?;
                }
                points.push(p);
            }
            Ok(points)
        }
    }
}

/// The object's signed distance at each point, in `f64`.
pub fn distances(object: &Instance<Shape>, points: &[[f64; 3]]) -> Vec<f64> {
    points.iter().map(|p| object.distance(Vec3::new(p[0], p[1], p[2]))).collect()
}

/// `distances` encoded in `format`.
pub fn write_distances(distances: &[f64], format: PointFormat) -> Vec<u8> {
    match format {
        PointFormat::F64 => distances.iter().flat_map(|d| d.to_le_bytes()).collect(),
        PointFormat::Csv => {
            let mut s = String::with_capacity(distances.len() * 20);
            for d in distances {
                writeln!(s, "{d:?}").expect("writing to a String cannot fail");
            }
            s.into_bytes()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"{
      "camera": {"fov": 40, "position": [0, 0, 0]},
      "pointlights": [],
      "objects": [
        {"kind": "sphere", "position": [1, 2, 3], "params": {"radius": 0.5}},
        {"kind": "box", "position": [10, 0, 0], "rotation": [0, 0, 90], "params": {"extents": [2, 0.5, 0.5]}}
      ]
    }"#;

    fn probe(index: usize, convention: RotationConvention, points: &[[f64; 3]]) -> Vec<f64> {
        let scene = Scene::from_json(SCENE, "test.json").unwrap();
        distances(&object(&scene, index, convention).unwrap(), points)
    }

    #[test]
    fn distances_of_a_placed_sphere() {
        let d = probe(0, RotationConvention::Course, &[[1.0, 2.0, 3.0], [1.0, 2.0, 5.0], [4.0, 6.0, 3.0]]);
        assert_eq!(d, vec![-0.5, 1.5, 4.5]);
    }

    #[test]
    fn rotation_follows_the_convention() {
        // course: local +x points along world −y, so the long side is along world y.
        let p = [[10.0, 3.0, 0.0], [12.0, 0.0, 0.0]];
        let course = probe(1, RotationConvention::Course, &p);
        assert!((course[0] - 1.0).abs() < 1e-12 && (course[1] - 1.5).abs() < 1e-12, "{course:?}");
        // Both conventions rotate by ±90° about z, so the box is symmetric either way.
        let sphere = probe(1, RotationConvention::Sphere, &p);
        assert!((sphere[0] - 1.0).abs() < 1e-12, "{sphere:?}");
    }

    #[test]
    fn an_object_index_out_of_range_is_a_usage_error() {
        let scene = Scene::from_json(SCENE, "test.json").unwrap();
        let err = object(&scene, 2, RotationConvention::Course).unwrap_err();
        assert_eq!(err.to_string(), "--object: the scene has 2 objects (0..=1), got 2");
    }

    #[test]
    fn csv_in_and_out() {
        let points = read_points(b"# x y z\n1, 2, 3\n\n 4 5\t6 \n-1e-3,0.5,7\n", PointFormat::Csv).unwrap();
        assert_eq!(points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [-1e-3, 0.5, 7.0]]);
        let text = write_distances(&[0.1, -2.0, 1.0 / 3.0], PointFormat::Csv);
        let back: Vec<f64> = std::str::from_utf8(&text).unwrap().lines().map(|l| l.parse().unwrap()).collect();
        assert_eq!(back, vec![0.1, -2.0, 1.0 / 3.0], "the decimal form reads back exactly");
        let err = read_points(b"1,2\n", PointFormat::Csv).unwrap_err().to_string();
        assert!(err.contains("line 1: expected 3 numbers"), "{err}");
        let err = read_points(b"1,2,x\n", PointFormat::Csv).unwrap_err().to_string();
        assert!(err.contains("not a number: \"x\""), "{err}");
    }

    #[test]
    fn raw_f64_in_and_out() {
        let raw: Vec<u8> = [1.0f64, 2.0, 5.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let points = read_points(&raw, PointFormat::F64).unwrap();
        assert_eq!(points, vec![[1.0, 2.0, 5.0]]);
        let out = write_distances(&probe(0, RotationConvention::Course, &points), PointFormat::F64);
        assert_eq!(out, 1.5f64.to_le_bytes().to_vec());
        assert!(read_points(&raw[..20], PointFormat::F64).is_err());
    }
}
