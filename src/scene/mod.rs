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
    /// Whether the file gave its lights as a `pointlights` list rather than
    /// one `pointlight`: how messages name a light (`pointlights[2]`).
    pub lights_listed: bool,
    pub objects: Vec<Object>,
    /// The `render` block with defaults filled in.
    pub settings: Settings,
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        Scene::from_json(&Scene::read_text(path)?, &path.display().to_string())
    }

    /// A scene file's text, for [`Scene::from_json`] (and whatever else
    /// wants the same bytes, such as their hash, without a second read).
    pub fn read_text(path: &Path) -> Result<String> {
        std::fs::read_to_string(path).map_err(|e| match e.kind() {
            // Bytes that are not UTF-8 are malformed input, not a file that cannot be read.
            std::io::ErrorKind::InvalidData => {
                Error::invalid(&path.display().to_string(), "", "not UTF-8 text (a scene file is JSON)")
            }
            _ => Error::io(path, &e),
        })
    }

    /// The first length or emission in the scene, or distance in
    /// `settings`, whose magnitude exceeds `limit`, as (JSON path, value):
    /// what the renderer refuses to take in a precision whose squares of it
    /// would overflow (`engine::check_magnitudes`). A shape is named by its
    /// `params` (its [`Shape::extent`]).
    pub fn magnitude_over(&self, settings: &Settings, limit: f64) -> Option<(String, f64)> {
        let over = |v: DVec3| v.abs().max_element() > limit;
        let largest = |v: DVec3| v.to_array().into_iter().max_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap_or(0.0);
        if over(self.camera.position) {
            return Some(("camera.position".into(), largest(self.camera.position)));
        }
        for (i, light) in self.lights.iter().enumerate() {
            let at = if self.lights_listed { format!("pointlights[{i}]") } else { "pointlight".to_string() };
            for (field, v) in [("position", light.position), ("emission", light.emission)] {
                if over(v) {
                    return Some((format!("{at}.{field}"), largest(v)));
                }
            }
        }
        for (i, object) in self.objects.iter().enumerate() {
            if over(object.position) {
                return Some((format!("objects[{i}].position"), largest(object.position)));
            }
            let extent = object.shape.extent();
            if extent > limit {
                return Some((format!("objects[{i}].params"), extent));
            }
        }
        (settings.max_distance > limit).then(|| ("render.max_distance".into(), settings.max_distance))
    }

    /// Parses and validates scene JSON; `file` names it in error messages.
    pub fn from_json(text: &str, file: &str) -> Result<Scene> {
        parse::parse_scene(text, file)
    }
}
