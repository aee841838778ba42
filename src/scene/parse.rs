//! The scene loader: JSON in, a validated [`Scene`] out, or an error that
//! names the JSON path of the offending value.
//!
//! The document is walked by hand rather than through serde derives so that
//! every message can say exactly where the problem is
//! (`objects[3].params.radius: must be > 0, got -1`). The walk is over a
//! [`json::Tape`] borrowed from the text, and `objects` is not read as one
//! tape: each object is read into the same tape, turned into an [`Object`]
//! and cleared as the parser goes (a scene of 100,000 objects loads in a fraction of
//! the memory and time of a whole `serde_json::Value`). A path is written
//! out only for an error ([`Node::path`]).

use super::json::{self, Entry, Key, Push, Tape};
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

/// The keys the format knows, by where they may appear (each list is what
/// `allow_only` or `only` takes there).
mod keys {
    pub(super) const TOP: [&str; 5] = ["camera", "pointlight", "pointlights", "objects", "render"];
    pub(super) const CAMERA: [&str; 3] = ["fov", "position", "rotation"];
    pub(super) const LIGHT: [&str; 2] = ["position", "emission"];
    pub(super) const OBJECT: [&str; 7] = ["kind", "position", "rotation", "reflection", "shininess", "color", "params"];
    pub(super) const VECTOR: [&str; 3] = ["x", "y", "z"];
    pub(super) const SPHERE: [&str; 1] = ["radius"];
    pub(super) const PLANE: [&str; 2] = ["normal", "displacement"];
    pub(super) const BOX: [&str; 1] = ["extents"];
    pub(super) const TORUS: [&str; 2] = ["r1", "r2"];
    pub(super) const CONE: [&str; 3] = ["r_bottom", "r_top", "half_height"];
    pub(super) const OCTAHEDRON: [&str; 1] = ["s"];
    pub(super) const BOXFRAME: [&str; 2] = ["extents", "thickness"];
    pub(super) const MANDELBULB: [&str; 3] = ["power", "iterations", "bailout"];
    pub(super) const RENDER: [&str; 15] = [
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
    ];
    #[cfg(test)]
    pub(super) const EVERY: [&[&str]; 14] = [
        &TOP,
        &CAMERA,
        &LIGHT,
        &OBJECT,
        &VECTOR,
        &SPHERE,
        &PLANE,
        &BOX,
        &TORUS,
        &CONE,
        &OCTAHEDRON,
        &BOXFRAME,
        &MANDELBULB,
        &RENDER,
    ];
}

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
    root.allow_only(&keys::TOP)?;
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

/// The document's top level: every field but `objects` as a tape (in
/// `rest`, with `objects` as null), and `objects` read one object at a time
/// into the scene's objects, or the first error among them.
struct TopLevel<'t> {
    rest: Tape<'t>,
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

impl TopLevelSeed<'_> {
    /// A top level that is not an object, kept for the walk to refuse by its type.
    fn other<'t>(entry: Entry<'t>) -> TopLevel<'t> {
        TopLevel { rest: vec![entry], objects: None }
    }
}

impl<'de> Visitor<'de> for TopLevelSeed<'_> {
    type Value = TopLevel<'de>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a scene object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<TopLevel<'de>, A::Error> {
        let mut rest = vec![Entry::Object { end: 0 }];
        let mut objects = None;
        while let Some(Key(key)) = map.next_key()? {
            let objects_here = key == "objects";
            let print = json::fingerprint(&key);
            rest.push(Entry::Key(key, print));
            if objects_here {
                // A second `objects` replaces the first, as a repeated key
                // does everywhere (see `json::get`).
                objects = Some(map.next_value_seed(ObjectsSeed { file: self.file })?);
                rest.push(Entry::Null);
            } else {
                map.next_value_seed(Push(&mut rest))?;
            }
        }
        rest[0] = Entry::Object { end: rest.len() };
        Ok(TopLevel { rest, objects })
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<TopLevel<'de>, A::Error> {
        let mut rest = Tape::new();
        Push(&mut rest).visit_seq(seq)?;
        Ok(TopLevel { rest, objects: None })
    }
    fn visit_unit<E: de::Error>(self) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::Null))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::Bool(v)))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::Number(v as f64)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::Number(v as f64)))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::Number(v)))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<TopLevel<'de>, E> {
        Ok(Self::other(Entry::String(Cow::Owned(v.to_owned()))))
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
        Err(Node::root(&ABSENT, self.file).absent("objects").error(format!("must be an array, got {got}")))
    }
}

impl<'de> Visitor<'de> for ObjectsSeed<'_> {
    type Value = Result<Vec<Object>>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array of objects")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Self::Value, A::Error> {
        let root = Node::root(&ABSENT, self.file);
        let list = root.absent("objects");
        let mut objects = Vec::new();
        // One tape for every object, cleared in between: no allocation for
        // the tree once it has the room of the largest object.
        let mut tape = Tape::new();
        let mut index = 0;
        while seq.next_element_seed(Push(&mut tape))?.is_some() {
            let node =
                Node { tape: &tape, at: 0, step: Some(Step::Index(index)), parent: Some(&list), file: self.file };
            match object(&node) {
                Ok(o) => objects.push(o),
                Err(e) => {
                    // Read, not skipped (`IgnoredAny` lets numbers such as
                    // 1e999 through): malformed JSON comes before an error.
                    tape.clear();
                    while seq.next_element_seed(Push(&mut tape))?.is_some() {
                        tape.clear();
                    }
                    return Ok(Err(e));
                }
            }
            tape.clear();
            index += 1;
        }
        objects.shrink_to_fit();
        Ok(Ok(objects))
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<Self::Value, A::Error> {
        Push(&mut Tape::new()).visit_map(map)?;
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
    node.allow_only(&keys::CAMERA)?;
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
    node.allow_only(&keys::LIGHT)?;
    let emission_node = node.required("emission")?;
    let emission = emission_node.vec3()?;
    if emission.min_element() < 0.0 {
        return Err(emission_node.error(format!("must not be negative, got {}", show(emission))));
    }
    Ok(PointLight { position: node.required("position")?.vec3()?, emission })
}

fn object(node: &Node) -> Result<Object> {
    let [kind_node, position, rotation, reflection, shininess, color_node, params] = node.only(&keys::OBJECT)?;
    let kind_node = kind_node.ok_or_else(|| node.missing("kind"))?;
    let kind = kind_node.string()?;
    let shape = match kind {
        "mandelbulb" => match params {
            Some(p) => mandelbulb(&p)?,
            None => Shape::Mandelbulb(Mandelbulb::default()),
        },
        _ if KINDS.contains(&kind) => shape(kind, &params.ok_or_else(|| node.missing("params"))?)?,
        _ => {
            return Err(kind_node.error(format!(
                "unknown kind {} (expected one of: {})",
                quote(kind),
                KINDS.join(", ")
            )));
        }
    };

    let color = match &color_node {
        Some(c) => c.vec3()?,
        None => DVec3::splat(0.8),
    };
    if let Some(c) = color_node
        && (color.min_element() < 0.0 || color.max_element() > 1.0)
    {
        return Err(c.error(format!("each component must be in 0..=1 (linear RGB), got {}", show(color))));
    }
    let number_or = |n: &Option<Node>, default: f64| n.as_ref().map_or(Ok(default), Node::number);
    let reflection_value = number_or(&reflection, 0.0)?;
    if let Some(n) = reflection.filter(|_| !(0.0..=1.0).contains(&reflection_value)) {
        return Err(n.error(format!("must be in 0..=1, got {reflection_value}")));
    }
    let shininess_value = number_or(&shininess, 15.0)?;
    if let Some(n) = shininess.filter(|_| shininess_value < 0.0) {
        return Err(n.error(format!("must be >= 0, got {shininess_value}")));
    }
    Ok(Object {
        shape,
        position: position.ok_or_else(|| node.missing("position"))?.vec3()?,
        rotation: rotation.map_or(Ok(DVec3::ZERO), |n| n.vec3())?,
        material: Material { color, reflection: reflection_value, shininess: shininess_value },
    })
}

fn shape(kind: &str, p: &Node) -> Result<Shape> {
    Ok(match kind {
        "sphere" => {
            p.allow_only(&keys::SPHERE)?;
            Shape::Sphere(Sphere { radius: p.required("radius")?.positive()? })
        }
        "plane" => {
            p.allow_only(&keys::PLANE)?;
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
            p.allow_only(&keys::BOX)?;
            Shape::Box(Cuboid { half_extents: p.required("extents")?.positive_vec3()? })
        }
        "torus" => {
            p.allow_only(&keys::TORUS)?;
            Shape::Torus(Torus {
                ring_radius: p.required("r1")?.positive()?,
                tube_radius: p.required("r2")?.positive()?,
            })
        }
        "cone" => cone(p)?,
        "octahedron" => {
            p.allow_only(&keys::OCTAHEDRON)?;
            Shape::Octahedron(Octahedron { size: p.required("s")?.positive()? })
        }
        "boxframe" => {
            p.allow_only(&keys::BOXFRAME)?;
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
    let (rb, rt, h) = if p.is_array() {
        let items = p.array()?;
        if items.len() != 3 {
            return Err(p.error(format!("must be [r_bottom, r_top, half_height], got {} numbers", items.len())));
        }
        (items[0].non_negative()?, items[1].non_negative()?, items[2].positive()?)
    } else {
        p.allow_only(&keys::CONE)?;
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
    p.allow_only(&keys::MANDELBULB)?;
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
    let mut tape = Tape::new();
    json::from_value(value, &mut tape);
    let node = Node::root(&tape, source);
    node.must_be_object()?;
    render_settings(&node, base.clone())
}

fn render_settings(node: &Node, base: Settings) -> Result<Settings> {
    node.allow_only(&keys::RENDER)?;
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
    tape: &'a [Entry<'a>],
    /// The value's index in `tape`.
    at: usize,
    step: Option<Step<'a>>,
    parent: Option<&'a Node<'a>>,
    file: &'a str,
}

/// What a field that is not there reads as (in errors that name it).
static ABSENT: [Entry<'static>; 1] = [Entry::Null];

impl<'a> Node<'a> {
    fn root(tape: &'a [Entry<'a>], file: &'a str) -> Node<'a> {
        Node { tape, at: 0, step: None, parent: None, file }
    }

    fn value(&self) -> &'a Entry<'a> {
        &self.tape[self.at]
    }

    fn type_name(&self) -> &'static str {
        json::type_name(self.value())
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

    /// The value at `at` in this node's tape, reached by `step`.
    fn child<'b>(&'b self, step: Step<'b>, at: usize) -> Node<'b> {
        Node { tape: self.tape, at, step: Some(step), parent: Some(self), file: self.file }
    }

    /// A field that is not there, for an error that names it.
    fn absent<'b>(&'b self, key: &'b str) -> Node<'b> {
        Node { tape: &ABSENT, at: 0, step: Some(Step::Key(key)), parent: Some(self), file: self.file }
    }

    fn missing(&self, key: &str) -> Error {
        self.absent(key).error("missing required field")
    }

    fn unknown_field(&self, key: &str, known: &[&str]) -> Error {
        self.absent(key).error(format!("unknown field (expected one of: {})", known.join(", ")))
    }

    fn is_object(&self) -> bool {
        matches!(self.value(), Entry::Object { .. })
    }

    fn is_array(&self) -> bool {
        matches!(self.value(), Entry::Array { .. })
    }

    fn must_be_object(&self) -> Result<()> {
        if self.is_object() { Ok(()) } else { Err(self.error(format!("must be an object, got {}", self.type_name()))) }
    }

    fn get<'b>(&'b self, key: &'b str) -> Option<Node<'b>> {
        let at = json::get(self.tape, self.at, key)?;
        Some(self.child(Step::Key(key), at))
    }

    fn required<'b>(&'b self, key: &'b str) -> Result<Node<'b>> {
        self.must_be_object()?;
        self.get(key).ok_or_else(|| self.missing(key))
    }

    /// Rejects fields the format does not know: a typo should not silently
    /// fall back to a default.
    fn allow_only(&self, known: &[&str]) -> Result<()> {
        self.must_be_object()?;
        for (key, print, _) in json::fields(self.tape, self.at) {
            if !known.iter().any(|k| json::same_key(key, print, k)) {
                return Err(self.unknown_field(key, known));
            }
        }
        Ok(())
    }

    /// The fields `known` of an object, in one pass: what `allow_only`
    /// and then `get` of each would give (an unknown field is an error; a
    /// key given twice counts by its last value).
    fn only<'b, const N: usize>(&'b self, known: &[&'b str; N]) -> Result<[Option<Node<'b>>; N]> {
        self.must_be_object()?;
        let mut at = [None; N];
        for (key, print, value) in json::fields(self.tape, self.at) {
            match known.iter().position(|k| json::same_key(key, print, k)) {
                Some(i) => at[i] = Some(value),
                None => return Err(self.unknown_field(key, known)),
            }
        }
        Ok(std::array::from_fn(|i| at[i].map(|value| self.child(Step::Key(known[i]), value))))
    }

    fn array(&self) -> Result<Vec<Node<'_>>> {
        if !self.is_array() {
            return Err(self.error(format!("must be an array, got {}", self.type_name())));
        }
        Ok(json::items(self.tape, self.at).enumerate().map(|(i, at)| self.child(Step::Index(i), at)).collect())
    }

    fn string(&self) -> Result<&'a str> {
        match self.value() {
            Entry::String(s) => Ok(s),
            _ => Err(self.error(format!("must be a string, got {}", self.type_name()))),
        }
    }

    fn number(&self) -> Result<f64> {
        let Entry::Number(v) = *self.value() else {
            return Err(self.error(format!("must be a number, got {}", self.type_name())));
        };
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
        if self.is_array() {
            let items = self.array()?;
            if items.len() != 3 {
                return Err(self.error(format!("must have 3 components, got {}", items.len())));
            }
            return Ok(DVec3::new(items[0].number()?, items[1].number()?, items[2].number()?));
        }
        if !self.is_object() {
            return Err(self.error(format!(
                "must be a vector {{\"x\":..,\"y\":..,\"z\":..}} or [x, y, z], got {}",
                self.type_name()
            )));
        }
        let [x, y, z] = self.only(&keys::VECTOR)?;
        let component = |n: Option<Node>, key| n.ok_or_else(|| self.missing(key))?.number();
        Ok(DVec3::new(component(x, "x")?, component(y, "y")?, component(z, "z")?))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_tell_the_formats_keys_apart() {
        let mut every: Vec<&str> = keys::EVERY.iter().flat_map(|list| list.iter().copied()).collect();
        every.sort_unstable();
        every.dedup();
        assert!(every.len() > 40, "{} keys", every.len());
        for (i, a) in every.iter().enumerate() {
            for b in &every[i + 1..] {
                assert_ne!(json::fingerprint(a), json::fingerprint(b), "{a} and {b}");
            }
        }
    }
}
