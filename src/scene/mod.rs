//! A scene as plain data: camera, point lights, objects and render settings,
//! as read from the JSON scene format (`docs/scene-format.md`).

pub mod generate;
mod json;
mod parse;

pub use parse::settings_over;

use crate::error::{Error, Result};
use crate::sdf::Shape;
use crate::settings::Settings;
use glam::DVec3;
use std::path::Path;

/// The camera as the scene describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// Vertical field of view, degrees.
    pub fov: f64,
    pub position: DVec3,
    /// Degrees about x, y, z (see `rotation.rs`).
    pub rotation: DVec3,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    pub position: DVec3,
    /// Linear RGB emission; how it falls off is `Settings::falloff`.
    pub emission: DVec3,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Linear RGB albedo, each in 0..=1.
    pub color: DVec3,
    /// Mirror reflectance in 0..=1.
    pub reflection: f64,
    /// Phong exponent.
    pub shininess: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub shape: Shape,
    pub position: DVec3,
    /// Degrees about x, y, z (see `rotation.rs`).
    pub rotation: DVec3,
    pub material: Material,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub camera: CameraSpec,
    pub lights: Vec<PointLight>,
    pub objects: Vec<Object>,
    /// The `render` block with defaults filled in.
    pub settings: Settings,
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            // Bytes that are not UTF-8 are malformed input, not a file that cannot be read.
            std::io::ErrorKind::InvalidData => {
                Error::invalid(&path.display().to_string(), "", "not UTF-8 text (a scene file is JSON)")
            }
            _ => Error::io(path, &e),
        })?;
        Scene::from_json(&text, &path.display().to_string())
    }

    /// Parses and validates scene JSON; `file` names it in error messages.
    pub fn from_json(text: &str, file: &str) -> Result<Scene> {
        parse::parse_scene(text, file)
    }
}
