//! The scene loader: JSON in, a validated [`Scene`] out, or an error that
//! names the JSON path of the offending value.
//!
//! The document is walked by hand rather than through serde derives so that
//! every message can say exactly where the problem is
//! (`objects[3].params.radius: must be > 0, got -1`). The walk is over a
//! [`Json`] tree borrowed from the text, and `objects` is not built as one
//! tree: each object's tree is read, turned into an [`Object`] and dropped
//! as the parser goes (a scene of 100,000 objects loads in a fraction of
//! the memory and time of a whole `serde_json::Value`). A path is written
//! out only for an error ([`Node::path`]).

use super::json::{Json, JsonVisitor, Key};
use super::{CameraSpec, Material, Object, PointLight, Scene};
use crate::error::{Error, Result};
use crate::rotation::RotationConvention;
use crate::sdf::{BoxFrame, Cone, Cuboid, KINDS, Mandelbulb, Octahedron, Plane, Shape, Sphere, Torus};
use crate::settings::{self, DEFAULT_SOFT_K, Falloff, Settings, Shadows, limits};
use glam::DVec3;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use std::borrow::Cow;
use std::fmt::Write;

pub(super) fn parse_scene(text: &str, file: &str) -> Result<Scene> {
    let json_error = |e: serde_json::Error| Error::Json {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        message: strip_position(&e.to_string()),
    };
    let mut de = serde_json::Deserializer::from_str(text);
    let top = TopLevelSeed { file }.deserialize(&mut de).map_err(json_error)?;
    de.end().map_err(json_error)?;
    // Checked in the order of the old whole-tree walk: the unknown fields,
    // the camera, the lights, the objects, the render block.
    let root = Node::root(&top.rest, file);
    let fields = match &top.rest {
        Json::Object(fields) => fields,
        other => return Err(root.error(format!("must be an object, got {}", other.type_name()))),
    };
    for (key, _) in fields {
        if !["camera", "pointlight", "pointlights", "objects", "render"].contains(&key.as_ref()) {
            return Err(root.unknown_field(key, &["camera", "pointlight", "pointlights", "objects", "render"]));
        }
    }
    let camera = camera(&root.required("camera")?)?;
    let lights = lights(&root)?;
    let objects = match top.objects {
        Some(objects) => objects?,
        None => return Err(root.missing("objects")),
    };
    let settings = match root.get("render") {
        Some(node) => render_settings(&node, Settings::default())?,
        None => Settings::default(),
    };
    let lights_listed = root.get("pointlights").is_some();
    Ok(Scene { camera, lights, lights_listed, objects, settings })
}

/// The document's top level: every field but `objects` as a tree (in
/// `rest`, with `objects` as null), and `objects` read one object at a time
/// into the scene's objects, or the first error among them.
struct TopLevel<'t> {
    rest: Json<'t>,
    objects: Option<Result<Vec<Object>>>,
}

/// Reads the top level (see [`TopLevel`]); `file` names the scene in
/// errors.
#[derive(Clone, Copy)]
struct TopLevelSeed<'f> {
    file: &'f str,
}

impl<'de> DeserializeSeed<'de> for TopLevelSeed<'_> {
    type Value = TopLevel<'de>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> std::result::Result<TopLevel<'de>, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for TopLevelSeed<'_> {
    type Value = TopLevel<'de>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a scene object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<TopLevel<'de>, A::Error> {
        let mut fields = Vec::new();
        let mut objects = None;
        while let Some(Key(key)) = map.next_key()? {
            if key == "objects" {
                // A second `objects` replaces the first, as a repeated key
                // does everywhere (see `Json::get`).
                objects = Some(map.next_value_seed(ObjectsSeed { file: self.file })?);
                fields.push((key, Json::Null));
            } else {
                fields.push((key, map.next_value()?));
            }
        }
        Ok(TopLevel { rest: Json::Object(fields), objects })
    }

    // Anything else is kept as it is, for the walk to refuse by its type.
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<TopLevel<'de>, A::Error> {
        Ok(TopLevel { rest: JsonVisitor.visit_seq(seq)?, objects: None })
    }
    fn visit_unit<E: de::Error>(self) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::Null, objects: None })
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::Bool(v), objects: None })
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::Number(v as f64), objects: None })
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::Number(v as f64), objects: None })
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::Number(v), objects: None })
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<TopLevel<'de>, E> {
        Ok(TopLevel { rest: Json::String(Cow::Owned(v.to_owned())), objects: None })
    }
}

/// Reads `objects`: an array is read an element at a time, each turned into
/// an [`Object`] as it comes (after the first error the rest is skipped);
/// anything else becomes the error that names its type.
struct ObjectsSeed<'f> {
    file: &'f str,
}

impl<'de> DeserializeSeed<'de> for ObjectsSeed<'_> {
    type Value = Result<Vec<Object>>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> std::result::Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl ObjectsSeed<'_> {
    fn not_an_array(&self, got: &str) -> Result<Vec<Object>> {
        let rest = Json::Null;
        let root = Node::root(&rest, self.file);
        Err(root.child(Step::Key("objects"), &rest).error(format!("must be an array, got {got}")))
    }
}

impl<'de> Visitor<'de> for ObjectsSeed<'_> {
    type Value = Result<Vec<Object>>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array of objects")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Self::Value, A::Error> {
        let rest = Json::Null;
        let root = Node::root(&rest, self.file);
        let list = root.child(Step::Key("objects"), &rest);
        let mut objects = Vec::new();
        let mut index = 0;
        while let Some(tree) = seq.next_element::<Json>()? {
            match object(&list.child(Step::Index(index), &tree)) {
                Ok(o) => objects.push(o),
                Err(e) => {
                    // Read, not skipped (`IgnoredAny` lets numbers such as
                    // 1e999 through): malformed JSON comes before an error.
                    while seq.next_element::<Json>()?.is_some() {}
                    return Ok(Err(e));
                }
            }
            index += 1;
        }
        objects.shrink_to_fit();
        Ok(Ok(objects))
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<Self::Value, A::Error> {
        JsonVisitor.visit_map(map)?;
        Ok(self.not_an_array("an object"))
    }
    fn visit_unit<E: de::Error>(self) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("null"))
    }
    fn visit_bool<E: de::Error>(self, _: bool) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("a boolean"))
    }
    fn visit_i64<E: de::Error>(self, _: i64) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("a number"))
    }
    fn visit_u64<E: de::Error>(self, _: u64) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("a number"))
    }
    fn visit_f64<E: de::Error>(self, _: f64) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("a number"))
    }
    fn visit_str<E: de::Error>(self, _: &str) -> std::result::Result<Self::Value, E> {
        Ok(self.not_an_array("a string"))
    }
}

/// serde_json appends " at line L column C"; we print the position first.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

fn camera(node: &Node) -> Result<CameraSpec> {
    node.allow_only(&["fov", "position", "rotation"])?;
    let fov_node = node.required("fov")?;
    let fov = fov_node.number()?;
    if !(fov > 0.0 && fov < 180.0) {
        return Err(fov_node.error(format!("must be between 0 and 180 degrees (exclusive), got {fov}")));
    }
    Ok(CameraSpec {
        fov,
        position: node.required("position")?.vec3()?,
        rotation: node.optional_vec3("rotation", DVec3::ZERO)?,
    })
}

fn lights(root: &Node) -> Result<Vec<PointLight>> {
    match (root.get("pointlight"), root.get("pointlights")) {
        (Some(_), Some(_)) => Err(root.error("give either `pointlight` or `pointlights`, not both")),
        (Some(one), None) => Ok(vec![light(&one)?]),
        (None, Some(many)) => many.array()?.iter().map(light).collect(),
        (None, None) => Err(root.error(
            "missing light: add `pointlight` {position, emission} or `pointlights` [...] (an empty list is allowed)",
        )),
    }
}

fn light(node: &Node) -> Result<PointLight> {
    node.allow_only(&["position", "emission"])?;
    let emission_node = node.required("emission")?;
    let emission = emission_node.vec3()?;
    if emission.min_element() < 0.0 {
        return Err(emission_node.error(format!("must not be negative, got {}", show(emission))));
    }
    Ok(PointLight { position: node.required("position")?.vec3()?, emission })
}

fn object(node: &Node) -> Result<Object> {
    node.allow_only(&["kind", "position", "rotation", "reflection", "shininess", "color", "params"])?;
    let kind_node = node.required("kind")?;
    let kind = kind_node.string()?;
    let shape = match kind {
        "mandelbulb" => match node.get("params") {
            Some(p) => mandelbulb(&p)?,
            None => Shape::Mandelbulb(Mandelbulb::default()),
        },
        _ if KINDS.contains(&kind) => shape(kind, &node.required("params")?)?,
        _ => {
            return Err(kind_node.error(format!(
                "unknown kind {} (expected one of: {})",
                quote(kind),
                KINDS.join(", ")
            )));
        }
    };

    let color_node = node.get("color");
    let color = match &color_node {
        Some(c) => c.vec3()?,
        None => DVec3::splat(0.8),
    };
    if let Some(c) = color_node
        && (color.min_element() < 0.0 || color.max_element() > 1.0)
    {
        return Err(c.error(format!("each component must be in 0..=1 (linear RGB), got {}", show(color))));
    }
    let reflection = node.optional_number("reflection", 0.0)?;
    if !(0.0..=1.0).contains(&reflection) {
        return Err(node.required("reflection")?.error(format!("must be in 0..=1, got {reflection}")));
    }
    let shininess = node.optional_number("shininess", 15.0)?;
    if shininess < 0.0 {
        return Err(node.required("shininess")?.error(format!("must be >= 0, got {shininess}")));
    }
    Ok(Object {
        shape,
        position: node.required("position")?.vec3()?,
        rotation: node.optional_vec3("rotation", DVec3::ZERO)?,
        material: Material { color, reflection, shininess },
    })
}

fn shape(kind: &str, p: &Node) -> Result<Shape> {
    Ok(match kind {
        "sphere" => {
            p.allow_only(&["radius"])?;
            Shape::Sphere(Sphere { radius: p.required("radius")?.positive()? })
        }
        "plane" => {
            p.allow_only(&["normal", "displacement"])?;
            let normal_node = p.required("normal")?;
            let normal = normal_node.vec3()?;
            let length = normal.length();
            if length <= 1e-12 {
                return Err(normal_node.error("must not be the zero vector"));
            }
            // |normal|² overflows for components beyond ~1e154: scale those first.
            let normal =
                if length.is_finite() { normal / length } else { (normal / normal.abs().max_element()).normalize() };
            let displacement = p.required("displacement")?.number()?;
            Shape::Plane(Plane { normal, displacement })
        }
        "box" => {
            p.allow_only(&["extents"])?;
            Shape::Box(Cuboid { half_extents: p.required("extents")?.positive_vec3()? })
        }
        "torus" => {
            p.allow_only(&["r1", "r2"])?;
            Shape::Torus(Torus {
                ring_radius: p.required("r1")?.positive()?,
                tube_radius: p.required("r2")?.positive()?,
            })
        }
        "cone" => cone(p)?,
        "octahedron" => {
            p.allow_only(&["s"])?;
            Shape::Octahedron(Octahedron { size: p.required("s")?.positive()? })
        }
        "boxframe" => {
            p.allow_only(&["extents", "thickness"])?;
            let half_extents = p.required("extents")?.positive_vec3()?;
            let thickness_node = p.required("thickness")?;
            let thickness = thickness_node.positive()?;
            // Bars on opposite edges of a face meet once the thickness
            // reaches the half size: the frame would be a solid box.
            let limit = half_extents.min_element();
            if thickness >= limit {
                return Err(thickness_node.error(format!(
                    "must be less than min(extents) = {limit} (thicker bars close the faces), got {thickness}"
                )));
            }
            Shape::BoxFrame(BoxFrame { half_extents, thickness })
        }
        other => unreachable!("kind {other} is checked by the caller"),
    })
}

/// `[r_bottom, r_top, half_height]` as in the course files, or the same as
/// named fields.
fn cone(p: &Node) -> Result<Shape> {
    let (rb, rt, h) = if p.value.as_array().is_some() {
        let items = p.array()?;
        if items.len() != 3 {
            return Err(p.error(format!("must be [r_bottom, r_top, half_height], got {} numbers", items.len())));
        }
        (items[0].non_negative()?, items[1].non_negative()?, items[2].positive()?)
    } else {
        p.allow_only(&["r_bottom", "r_top", "half_height"])?;
        (
            p.required("r_bottom")?.non_negative()?,
            p.required("r_top")?.non_negative()?,
            p.required("half_height")?.positive()?,
        )
    };
    if rb == 0.0 && rt == 0.0 {
        return Err(p.error("r_bottom and r_top must not both be 0"));
    }
    Ok(Shape::Cone(Cone { bottom_radius: rb, top_radius: rt, half_height: h }))
}

fn mandelbulb(p: &Node) -> Result<Shape> {
    p.allow_only(&["power", "iterations", "bailout"])?;
    let power = p.optional_number("power", Mandelbulb::DEFAULT_POWER)?;
    if !(2.0..=32.0).contains(&power) {
        return Err(p.required("power")?.error(format!("must be in 2..=32, got {power}")));
    }
    let iterations = match p.get("iterations") {
        Some(n) => n.integer(1, 1000)? as u32,
        None => Mandelbulb::DEFAULT_ITERATIONS,
    };
    let bailout = p.optional_number("bailout", Mandelbulb::DEFAULT_BAILOUT)?;
    if !(2.0..=1e6).contains(&bailout) {
        return Err(p.required("bailout")?.error(format!("must be in 2..=1e6, got {bailout}")));
    }
    Ok(Shape::Mandelbulb(Mandelbulb { power, iterations, bailout }))
}

/// `base` with the settings of a `render` block `value` (the scene format's
/// keys, checked as in a scene file) applied over it: what the Python API's
/// `render(scene, epsilon=...)` uses. Errors name `source` and the key.
pub fn settings_over(base: &Settings, value: &Value, source: &str) -> Result<Settings> {
    let value = Json::from_value(value);
    let node = Node::root(&value, source);
    node.object()?;
    render_settings(&node, base.clone())
}

fn render_settings(node: &Node, base: Settings) -> Result<Settings> {
    node.allow_only(&[
        "width",
        "height",
        "spp",
        "max_depth",
        "shadows",
        "soft_k",
        "falloff",
        "ambient",
        "specular",
        "background",
        "exposure",
        "epsilon",
        "max_distance",
        "max_steps",
        "rotation_convention",
    ])?;
    let mut s = base;
    let int = |key: &str, lo: u64, hi: u64, default: u32| -> Result<u32> {
        Ok(match node.get(key) {
            Some(n) => n.integer(lo, hi)? as u32,
            None => default,
        })
    };
    s.width = int("width", 1, limits::MAX_SIDE as u64, s.width)?;
    s.height = int("height", 1, limits::MAX_SIDE as u64, s.height)?;
    if let Err(why) = settings::check_resolution(s.width as u64, s.height as u64) {
        return Err(node.error(why));
    }
    s.spp = int("spp", 1, limits::MAX_SPP as u64, s.spp)?;
    s.max_depth = int("max_depth", 0, limits::MAX_DEPTH as u64, s.max_depth)?;
    s.max_steps = int("max_steps", 1, limits::MAX_STEPS as u64, s.max_steps)?;

    let soft_k = match node.get("soft_k") {
        Some(k) => Some(k.positive()?),
        None => None,
    };
    if let Some(n) = node.get("shadows") {
        s.shadows = match n.string()? {
            "none" => Shadows::None,
            "hard" => Shadows::Hard,
            // Soft over soft keeps the base's k.
            "soft" => match s.shadows {
                Shadows::Soft { k } => Shadows::Soft { k },
                _ => Shadows::Soft { k: DEFAULT_SOFT_K },
            },
            other => return Err(n.error(format!("unknown shadows {} (expected none, hard or soft)", quote(other)))),
        };
    }
    if let Some(k) = soft_k {
        match &mut s.shadows {
            Shadows::Soft { k: old } => *old = k,
            _ => return Err(node.required("soft_k")?.error("only applies with \"shadows\": \"soft\"")),
        }
    }
    if let Some(n) = node.get("falloff") {
        let name = n.string()?;
        s.falloff = Falloff::from_name(name).ok_or_else(|| {
            n.error(format!("unknown falloff {} (expected one of: {})", quote(name), Falloff::NAMES.join(", ")))
        })?;
    }
    if let Some(n) = node.get("rotation_convention") {
        let name = n.string()?;
        s.rotation_convention = RotationConvention::from_name(name).ok_or_else(|| {
            n.error(format!(
                "unknown rotation convention {} (expected one of: {})",
                quote(name),
                RotationConvention::NAMES.join(", ")
            ))
        })?;
    }
    if let Some(n) = node.get("ambient") {
        s.ambient = n.non_negative()?;
    }
    if let Some(n) = node.get("specular") {
        s.specular = n.non_negative()?;
    }
    if let Some(n) = node.get("background") {
        let b = n.vec3()?;
        if b.min_element() < 0.0 {
            return Err(n.error(format!("must not be negative, got {}", show(b))));
        }
        s.background = b.to_array();
    }
    if let Some(n) = node.get("exposure") {
        s.exposure = n.positive()?;
    }
    if let Some(n) = node.get("epsilon") {
        s.epsilon = n.positive()?;
        if s.epsilon >= 1.0 {
            return Err(n.error(format!("must be < 1, got {}", s.epsilon)));
        }
    }
    if let Some(n) = node.get("max_distance") {
        s.max_distance = n.positive()?;
    }
    Ok(s)
}

fn show(v: DVec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// One step of a JSON path.
#[derive(Clone, Copy)]
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// A value in the document and where it is: the step from its parent, and
/// the parent (none at the top). The path is written out only for an error.
struct Node<'a> {
    value: &'a Json<'a>,
    step: Option<Step<'a>>,
    parent: Option<&'a Node<'a>>,
    file: &'a str,
}

impl<'a> Node<'a> {
    fn root(value: &'a Json<'a>, file: &'a str) -> Node<'a> {
        Node { value, step: None, parent: None, file }
    }

    /// `.key` for identifier keys and `["..."]` for any other key, so that a
    /// path reads back unambiguously and stays on one line.
    fn path(&self) -> String {
        let mut path = self.parent.map(Node::path).unwrap_or_default();
        match self.step {
            None => {}
            Some(Step::Key(key)) if !is_identifier(key) => path.push_str(&format!("[{}]", quote(key))),
            Some(Step::Key(key)) if path.is_empty() => path.push_str(key),
            Some(Step::Key(key)) => {
                path.push('.');
                path.push_str(key);
            }
            Some(Step::Index(i)) => {
                let _ = write!(path, "[{i}]");
            }
        }
        path
    }

    fn error(&self, message: impl Into<String>) -> Error {
        Error::invalid(self.file, &self.path(), message)
    }

    fn child<'b>(&'b self, step: Step<'b>, value: &'b Json<'b>) -> Node<'b> {
        Node { value, step: Some(step), parent: Some(self), file: self.file }
    }

    fn missing(&self, key: &str) -> Error {
        self.child(Step::Key(key), &Json::Null).error("missing required field")
    }

    fn unknown_field(&self, key: &str, known: &[&str]) -> Error {
        self.child(Step::Key(key), &Json::Null).error(format!("unknown field (expected one of: {})", known.join(", ")))
    }

    fn object(&self) -> Result<&'a [(Cow<'a, str>, Json<'a>)]> {
        self.value.as_object().ok_or_else(|| self.error(format!("must be an object, got {}", self.value.type_name())))
    }

    fn get<'b>(&'b self, key: &'b str) -> Option<Node<'b>> {
        let v = self.value.get(key)?;
        Some(self.child(Step::Key(key), v))
    }

    fn required<'b>(&'b self, key: &'b str) -> Result<Node<'b>> {
        self.object()?;
        self.get(key).ok_or_else(|| self.missing(key))
    }

    /// Rejects fields the format does not know: a typo should not silently
    /// fall back to a default.
    fn allow_only(&self, known: &[&str]) -> Result<()> {
        for (key, _) in self.object()? {
            if !known.contains(&key.as_ref()) {
                return Err(self.unknown_field(key, known));
            }
        }
        Ok(())
    }

    fn array(&self) -> Result<Vec<Node<'_>>> {
        let items = self
            .value
            .as_array()
            .ok_or_else(|| self.error(format!("must be an array, got {}", self.value.type_name())))?;
        Ok(items.iter().enumerate().map(|(i, v)| self.child(Step::Index(i), v)).collect())
    }

    fn string(&self) -> Result<&'a str> {
        match self.value {
            Json::String(s) => Ok(s),
            other => Err(self.error(format!("must be a string, got {}", other.type_name()))),
        }
    }

    fn number(&self) -> Result<f64> {
        let v = self
            .value
            .as_f64()
            .ok_or_else(|| self.error(format!("must be a number, got {}", self.value.type_name())))?;
        if !v.is_finite() {
            return Err(self.error(format!("must be finite, got {v}")));
        }
        Ok(v)
    }

    fn positive(&self) -> Result<f64> {
        let v = self.number()?;
        if v > 0.0 { Ok(v) } else { Err(self.error(format!("must be > 0, got {v}"))) }
    }

    fn non_negative(&self) -> Result<f64> {
        let v = self.number()?;
        if v >= 0.0 { Ok(v) } else { Err(self.error(format!("must be >= 0, got {v}"))) }
    }

    fn integer(&self, lo: u64, hi: u64) -> Result<u64> {
        let v = self.number()?;
        if v.fract() != 0.0 {
            return Err(self.error(format!("must be a whole number, got {v}")));
        }
        if v < lo as f64 || v > hi as f64 {
            return Err(self.error(format!("must be in {lo}..={hi}, got {v}")));
        }
        Ok(v as u64)
    }

    /// `{"x":..,"y":..,"z":..}` or `[x, y, z]`.
    fn vec3(&self) -> Result<DVec3> {
        if let Some(items) = self.value.as_array() {
            if items.len() != 3 {
                return Err(self.error(format!("must have 3 components, got {}", items.len())));
            }
            let at = |i: usize| self.child(Step::Index(i), &items[i]).number();
            return Ok(DVec3::new(at(0)?, at(1)?, at(2)?));
        }
        if self.value.as_object().is_none() {
            return Err(self.error(format!(
                "must be a vector {{\"x\":..,\"y\":..,\"z\":..}} or [x, y, z], got {}",
                self.value.type_name()
            )));
        }
        self.allow_only(&["x", "y", "z"])?;
        Ok(DVec3::new(self.required("x")?.number()?, self.required("y")?.number()?, self.required("z")?.number()?))
    }

    fn positive_vec3(&self) -> Result<DVec3> {
        let v = self.vec3()?;
        if v.min_element() > 0.0 {
            Ok(v)
        } else {
            Err(self.error(format!("each component must be > 0, got {}", show(v))))
        }
    }

    fn optional_number(&self, key: &str, default: f64) -> Result<f64> {
        match self.get(key) {
            Some(n) => n.number(),
            None => Ok(default),
        }
    }

    fn optional_vec3(&self, key: &str, default: DVec3) -> Result<DVec3> {
        match self.get(key) {
            Some(n) => n.vec3(),
            None => Ok(default),
        }
    }
}

fn is_identifier(key: &str) -> bool {
    let mut chars = key.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `s` as a JSON string literal that is also one printable line: control
/// characters and line separators are escaped (`\n`, `\u001b`).
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() || c == '\u{2028}' || c == '\u{2029}' => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
