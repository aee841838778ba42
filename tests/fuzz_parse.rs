//! Fuzzing of the scene loader, `Scene::from_json`.
//!
//! Inputs come three ways: arbitrary JSON (free-form and scene-shaped),
//! edits of the real scenes in `scenes/` at a random node, and byte-level
//! damage of their text. Every input must load without a panic, within
//! [`TIME_LIMIT`], without any allocation over [`MAX_ALLOCATION`]; an error
//! must be one line that names a real place in the input, and an accepted
//! scene must satisfy the validator's invariants. `tests/corpus/parse/` holds
//! inputs that once failed plus one per error kind, each with its expected
//! outcome.
//!
//! `cargo test` runs a short pass (2000 cases per strategy). The long pass
//! sets the cases per strategy, and optionally the seed it prints:
//!
//! ```text
//! SPHERE_FUZZ_CASES=1000000 cargo test --release --test fuzz_parse -- --nocapture fuzz_
//! SPHERE_FUZZ_SEED=12345 ...   # repeat a long pass
//! ```

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use serde_json::Value;
use sphere::sdf::Shape;
use sphere::settings::{Shadows, check_resolution, limits};
use sphere::{Error, Scene};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// No input may take longer than this to load (the real scenes take well
/// under a millisecond).
const TIME_LIMIT: Duration = Duration::from_secs(1);
/// No single allocation, and no peak of live bytes, of a load may exceed
/// this: a scene asking for a huge image or object count must be refused
/// before anything is allocated for it.
const MAX_ALLOCATION: usize = 64 << 20;
/// The file name passed to `from_json` by the generated inputs.
const FILE: &str = "fuzz.json";

// ---------------------------------------------------------------------------
// Allocation guard: counts the allocations of the current thread while armed.
// Thread-local so that tests running in parallel do not see each other.

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn note(grow: usize, shrink: usize) {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    let _ = ARMED.try_with(|armed| {
        if armed.get() {
            LARGEST.set(LARGEST.get().max(grow));
            let live = LIVE.get() + grow as isize - shrink as isize;
            LIVE.set(live);
            PEAK.set(PEAK.get().max(live));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size(), 0);
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size(), 0);
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(0, layout.size());
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size, layout.size());
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f`, returning its result with the largest single allocation and the
/// peak of live bytes it caused on this thread.
fn measure<T>(f: impl FnOnce() -> T) -> (T, usize, usize) {
    LARGEST.set(0);
    LIVE.set(0);
    PEAK.set(0);
    ARMED.set(true);
    let out = f();
    ARMED.set(false);
    (out, LARGEST.get(), PEAK.get().max(0) as usize)
}

// ---------------------------------------------------------------------------
// The oracle: one input through `from_json`, with every assertion.

#[derive(Debug, PartialEq)]
enum Verdict {
    Ok,
    Json(String),
    Invalid(String),
}

fn check(text: &str, file: &str) -> Result<Verdict, String> {
    let start = Instant::now();
    let (result, largest, peak) = measure(|| std::panic::catch_unwind(|| Scene::from_json(text, file)));
    let elapsed = start.elapsed();
    let result = result.map_err(|panic| format!("panicked: {}", panic_message(&panic)))?;
    if elapsed > TIME_LIMIT {
        return Err(format!("took {elapsed:?} (limit {TIME_LIMIT:?})"));
    }
    if largest > MAX_ALLOCATION || peak > MAX_ALLOCATION {
        return Err(format!("allocated {largest} bytes at once, {peak} bytes at peak (limit {MAX_ALLOCATION})"));
    }
    match result {
        Ok(scene) => {
            check_scene(&scene, text, file)?;
            Ok(Verdict::Ok)
        }
        Err(e) => {
            check_error(&e, text, file)?;
            Ok(match e {
                Error::Json { .. } => Verdict::Json(e.to_string()),
                _ => Verdict::Invalid(e.to_string()),
            })
        }
    }
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".to_string()
    }
}

macro_rules! ensure {
    ($cond:expr, $($fmt:tt)+) => {
        if !$cond {
            return Err(format!($($fmt)+));
        }
    };
}

const TYPE_NAMES: [&str; 6] = ["null", "a boolean", "a number", "a string", "an array", "an object"];

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => TYPE_NAMES[0],
        Value::Bool(_) => TYPE_NAMES[1],
        Value::Number(_) => TYPE_NAMES[2],
        Value::String(_) => TYPE_NAMES[3],
        Value::Array(_) => TYPE_NAMES[4],
        Value::Object(_) => TYPE_NAMES[5],
    }
}

/// Messages without a path: they are about the document as a whole.
const ROOT_MESSAGES: [&str; 3] = ["must be an object, got ", "give either `pointlight`", "missing light: "];

fn check_error(e: &Error, text: &str, file: &str) -> Result<(), String> {
    let shown = e.to_string();
    ensure!(
        !shown.chars().any(|c| c.is_control() || c == '\u{2028}' || c == '\u{2029}'),
        "error is not a single printable line: {shown:?}"
    );
    match e {
        Error::Json { file: f, line, column, message } => {
            ensure!(f == file, "error names file {f:?}, not {file:?}: {shown:?}");
            ensure!(shown == format!("{file}:{line}:{column}: malformed JSON: {message}"), "bad form: {shown:?}");
            ensure!(!message.is_empty() && !message.contains(" at line "), "bad message: {shown:?}");
            ensure!(serde_json::from_str::<Value>(text).is_err(), "valid JSON reported as malformed: {shown:?}");
            // serde_json counts lines from 1 and columns as bytes into the line.
            let lines: Vec<&str> = text.split('\n').collect();
            ensure!(*line >= 1 && *line <= lines.len(), "line {line} outside the input: {shown:?}");
            ensure!(*column <= lines[line - 1].len(), "column {column} beyond line {line}: {shown:?}");
        }
        Error::Invalid { file: f, path, message } => {
            ensure!(f == file, "error names file {f:?}, not {file:?}: {shown:?}");
            let form =
                if path.is_empty() { format!("{file}: {message}") } else { format!("{file}: {path}: {message}") };
            ensure!(shown == form, "bad form: {shown:?}");
            ensure!(!message.is_empty(), "empty message: {shown:?}");
            let doc: Value = serde_json::from_str(text).map_err(|_| format!("malformed JSON reported as {shown:?}"))?;
            let steps = parse_path(path).map_err(|why| format!("bad path {path:?} ({why}): {shown:?}"))?;
            check_place(&doc, &steps, message).map_err(|why| format!("{why}: {shown:?}"))?;
            if steps.is_empty() {
                ensure!(ROOT_MESSAGES.iter().any(|m| message.starts_with(m)), "no path in {shown:?}");
            }
        }
        other => return Err(format!("unexpected kind of error from from_json: {other:?}")),
    }
    Ok(())
}

#[derive(Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Parses `camera.fov`, `objects[3].params`, `render["odd key"]`: `.key` for
/// identifier keys, `["..."]` (a JSON string) for any other key, `[i]` for
/// array items.
fn parse_path(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    let mut rest = path;
    while !rest.is_empty() {
        if let Some(inner) = rest.strip_prefix("[\"") {
            let mut end = None;
            let mut escaped = false;
            for (i, c) in inner.char_indices() {
                match c {
                    _ if escaped => escaped = false,
                    '\\' => escaped = true,
                    '"' => {
                        end = Some(i);
                        break;
                    }
                    _ => {}
                }
            }
            let end = end.ok_or("unterminated quoted key")?;
            let key: String = serde_json::from_str(&rest[1..end + 3]).map_err(|e| format!("quoted key: {e}"))?;
            if is_identifier(&key) {
                return Err(format!("{key} is quoted but need not be"));
            }
            rest = inner[end + 1..].strip_prefix(']').ok_or("no ] after a quoted key")?;
            steps.push(Step::Key(key));
        } else if let Some(inner) = rest.strip_prefix('[') {
            let end = inner.find(']').ok_or("no ] after an index")?;
            let digits = &inner[..end];
            if digits.is_empty()
                || !digits.bytes().all(|b| b.is_ascii_digit())
                || (digits.len() > 1 && digits.starts_with('0'))
            {
                return Err(format!("bad index {digits:?}"));
            }
            steps.push(Step::Index(digits.parse().map_err(|_| "index overflows")?));
            rest = &inner[end + 1..];
        } else {
            let inner = if steps.is_empty() { rest } else { rest.strip_prefix('.').ok_or("expected . or [")? };
            let end = inner.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(inner.len());
            if !is_identifier(&inner[..end]) {
                return Err(format!("bad key at {inner:?}"));
            }
            steps.push(Step::Key(inner[..end].to_string()));
            rest = &inner[end..];
        }
    }
    Ok(steps)
}

fn resolve<'a>(doc: &'a Value, steps: &[Step]) -> Result<&'a Value, String> {
    let mut node = doc;
    for (i, step) in steps.iter().enumerate() {
        node = match step {
            Step::Key(k) => node.as_object().and_then(|m| m.get(k)),
            Step::Index(n) => node.as_array().and_then(|a| a.get(*n)),
        }
        .ok_or_else(|| format!("path does not exist in the input after {} steps", i))?;
    }
    Ok(node)
}

/// The path must name the value the message is about: a present value, or
/// for a missing field an absent key of an object that is present.
fn check_place(doc: &Value, steps: &[Step], message: &str) -> Result<(), String> {
    if message == "missing required field" {
        let (last, parent) = steps.split_last().ok_or("a missing field without a path")?;
        let Step::Key(key) = last else { return Err("a missing field that is an array index".into()) };
        let parent = resolve(doc, parent)?;
        let map = parent.as_object().ok_or("the parent of a missing field is not an object")?;
        ensure!(!map.contains_key(key), "the \"missing\" field is present");
        return Ok(());
    }
    let node = resolve(doc, steps)?;
    if message.starts_with("unknown field") {
        ensure!(matches!(steps.last(), Some(Step::Key(_))), "an unknown field that is not a key");
        return Ok(());
    }
    // The value the message quotes must be the one at the path.
    if let Some((_, got)) = message.rsplit_once(", got ") {
        if TYPE_NAMES.contains(&got) {
            ensure!(type_name(node) == got, "says {got} but the input has {}", type_name(node));
        } else if message.starts_with("must have 3 components") || got.ends_with(" numbers") {
            let n = node.as_array().map(Vec::len);
            let count = got.trim_end_matches(" numbers");
            ensure!(n.map(|n| n.to_string()).as_deref() == Some(count), "says {got} items, input has {n:?}");
        } else if got.parse::<f64>().is_ok() {
            let v = node.as_f64().ok_or("quotes a number but the input is not one")?;
            ensure!(format!("{v}") == got, "quotes {got} but the input has {v}");
        } else if got.starts_with('[') {
            ensure!(node.is_array() || node.is_object(), "quotes a vector but the input is {}", type_name(node));
        }
    }
    Ok(())
}

fn finite(v: glam::DVec3) -> bool {
    v.is_finite()
}

/// What the validator promises about a scene it accepts.
fn check_scene(scene: &Scene, text: &str, file: &str) -> Result<(), String> {
    let doc: Value = serde_json::from_str(text).map_err(|e| format!("accepted malformed JSON ({e})"))?;
    let c = &scene.camera;
    ensure!(c.fov > 0.0 && c.fov < 180.0, "camera fov {}", c.fov);
    ensure!(finite(c.position) && finite(c.rotation), "camera {c:?}");
    let lights = match (doc.get("pointlight"), doc.get("pointlights")) {
        (Some(_), None) => 1,
        (None, Some(Value::Array(a))) => a.len(),
        other => return Err(format!("accepted lights {other:?}")),
    };
    ensure!(scene.lights.len() == lights, "{} lights from {lights} in the input", scene.lights.len());
    for l in &scene.lights {
        ensure!(finite(l.position) && finite(l.emission) && l.emission.min_element() >= 0.0, "light {l:?}");
    }
    let objects = doc["objects"].as_array().ok_or("accepted objects that are not an array")?;
    ensure!(
        scene.objects.len() == objects.len(),
        "{} objects from {} in the input",
        scene.objects.len(),
        objects.len()
    );
    for (o, input) in scene.objects.iter().zip(objects) {
        ensure!(input["kind"] == o.shape.kind(), "kind {} from {}", o.shape.kind(), input["kind"]);
        ensure!(finite(o.position) && finite(o.rotation), "object placement {o:?}");
        let m = &o.material;
        ensure!(finite(m.color) && m.color.min_element() >= 0.0 && m.color.max_element() <= 1.0, "colour {o:?}");
        ensure!((0.0..=1.0).contains(&m.reflection), "reflection {o:?}");
        ensure!(m.shininess.is_finite() && m.shininess >= 0.0, "shininess {o:?}");
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        let ok = match &o.shape {
            Shape::Sphere(s) => positive(s.radius),
            Shape::Plane(p) => {
                finite(p.normal) && (p.normal.length() - 1.0).abs() < 1e-12 && p.displacement.is_finite()
            }
            Shape::Box(b) => finite(b.half_extents) && b.half_extents.min_element() > 0.0,
            Shape::Torus(t) => positive(t.ring_radius) && positive(t.tube_radius),
            Shape::Cone(c) => {
                non_negative(c.bottom_radius)
                    && non_negative(c.top_radius)
                    && (c.bottom_radius > 0.0 || c.top_radius > 0.0)
                    && positive(c.half_height)
            }
            Shape::Octahedron(oc) => positive(oc.size),
            Shape::BoxFrame(f) => {
                finite(f.half_extents) && positive(f.thickness) && f.thickness < f.half_extents.min_element()
            }
            Shape::Mandelbulb(b) => {
                (2.0..=32.0).contains(&b.power)
                    && (1..=1000).contains(&b.iterations)
                    && (2.0..=1e6).contains(&b.bailout)
            }
        };
        ensure!(ok, "shape {:?}", o.shape);
    }
    let s = &scene.settings;
    ensure!(check_resolution(s.width as u64, s.height as u64).is_ok(), "size {}x{}", s.width, s.height);
    ensure!((1..=limits::MAX_SPP).contains(&s.spp), "spp {}", s.spp);
    ensure!(s.max_depth <= limits::MAX_DEPTH, "max_depth {}", s.max_depth);
    ensure!((1..=limits::MAX_STEPS).contains(&s.max_steps), "max_steps {}", s.max_steps);
    if let Shadows::Soft { k } = s.shadows {
        ensure!(k.is_finite() && k > 0.0, "soft_k {k}");
    }
    ensure!(s.ambient.is_finite() && s.ambient >= 0.0, "ambient {}", s.ambient);
    ensure!(s.specular.is_finite() && s.specular >= 0.0, "specular {}", s.specular);
    ensure!(s.background.iter().all(|b| b.is_finite() && *b >= 0.0), "background {:?}", s.background);
    ensure!(s.exposure.is_finite() && s.exposure > 0.0, "exposure {}", s.exposure);
    ensure!(s.epsilon > 0.0 && s.epsilon < 1.0, "epsilon {}", s.epsilon);
    ensure!(s.max_distance.is_finite() && s.max_distance > 0.0, "max_distance {}", s.max_distance);
    // The scene depends on the JSON value only, not on how it is spelled.
    // (Skipped when serde_json, without its float_roundtrip feature, reads
    // back its own output of a number 1 ulp off: then the value differs.)
    let canonical = doc.to_string();
    if serde_json::from_str::<Value>(&canonical).is_ok_and(|again| again == doc) {
        let again = Scene::from_json(&canonical, file).map_err(|e| format!("canonical text refused: {e}"))?;
        ensure!(again == *scene, "canonical text gives another scene");
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// A JSON tree that can hold any number literal (huge integers, `1e999`) and
// duplicate keys, which serde_json::Value cannot.

#[derive(Clone, Debug)]
enum Json {
    Null,
    Bool(bool),
    Num(String),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl Json {
    fn from_value(v: &Value) -> Json {
        match v {
            Value::Null => Json::Null,
            Value::Bool(b) => Json::Bool(*b),
            Value::Number(n) => Json::Num(n.to_string()),
            Value::String(s) => Json::Str(s.clone()),
            Value::Array(a) => Json::Arr(a.iter().map(Json::from_value).collect()),
            Value::Object(m) => Json::Obj(m.iter().map(|(k, v)| (k.clone(), Json::from_value(v))).collect()),
        }
    }

    fn text(&self) -> String {
        let mut out = String::new();
        self.write(&mut out);
        out
    }

    fn write(&self, out: &mut String) {
        let string = |s: &str, out: &mut String| out.push_str(&serde_json::to_string(s).unwrap());
        match self {
            Json::Null => out.push_str("null"),
            Json::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Json::Num(n) => out.push_str(n),
            Json::Str(s) => string(s, out),
            Json::Arr(items) => {
                out.push('[');
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    item.write(out);
                }
                out.push(']');
            }
            Json::Obj(entries) => {
                out.push('{');
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    string(k, out);
                    out.push(':');
                    v.write(out);
                }
                out.push('}');
            }
        }
    }

    fn children_mut(&mut self) -> Vec<&mut Json> {
        match self {
            Json::Arr(items) => items.iter_mut().collect(),
            Json::Obj(entries) => entries.iter_mut().map(|(_, v)| v).collect(),
            _ => Vec::new(),
        }
    }

    /// Every node as the child indices that lead to it, the root first.
    fn paths(&mut self, prefix: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        out.push(prefix.clone());
        for (i, child) in self.children_mut().into_iter().enumerate() {
            prefix.push(i);
            child.paths(prefix, out);
            prefix.pop();
        }
    }

    fn at(&mut self, path: &[usize]) -> &mut Json {
        match path.split_first() {
            None => self,
            Some((&i, rest)) => self.children_mut().swap_remove(i).at(rest),
        }
    }
}

// ---------------------------------------------------------------------------
// Generators.

/// Number literals at and around every limit the format has, and beyond f64.
#[rustfmt::skip]
const NUMBERS: &[&str] = &[
    "0", "-0", "-0.0", "0.0", "1", "-1", "0.5", "0.8", "2", "3", "8", "12", "15", "16", "32", "32.5", "64",
    "65", "40", "90", "179.99999999", "180", "1000", "1001", "32768", "32769", "1e6", "1000001", "10000000",
    "10000001", "4294967295", "4294967296", "1e9", "1000000000", "1e12", "-1e12", "1e-12", "1.1e-12", "1e-300",
    "5e-324", "1e154", "1e155", "1e200", "-1e200", "1e308", "-1e308", "1.7976931348623157e308", "1e-999",
    "18446744073709551615", "18446744073709551616", "-9223372036854775808", "-9223372036854775809",
    "123456789012345678901234567890", "0.30000000000000004", "1.5", "2.0", "1E2", "-0e0", "0.1e1",
];

/// Valid JSON number literals that no f64 can hold.
const OUT_OF_RANGE: &[&str] = &["1e309", "-1e309", "1e999", "-1e999", "2e308", "123e456789"];

/// Names the format knows, near misses, and strings that are numbers,
/// control characters or line breaks.
#[rustfmt::skip]
const STRINGS: &[&str] = &[
    "sphere", "plane", "box", "torus", "cone", "octahedron", "boxframe", "mandelbulb", "cylinder", "Sphere",
    " sphere", "sphere\n", "sphere\u{0}", "none", "hard", "soft", "fuzzy", "linear", "quadratic", "course",
    "NaN", "nan", "-NaN", "Infinity", "-Infinity", "inf", "1e999", "1", "-0", "", "null", "true", "\n", "\r\n",
    "a\u{2028}b", "\u{1b}[31mred", "\"", "\\", "ünïcödé", "😀", "\u{feff}", "\u{202e}abc", "\u{85}", "\t",
];

/// Every key the format knows, at any level.
#[rustfmt::skip]
const KEYS: &[&str] = &[
    "camera", "pointlight", "pointlights", "objects", "render", "fov", "position", "rotation", "emission",
    "kind", "reflection", "shininess", "color", "params", "radius", "normal", "displacement", "extents", "r1",
    "r2", "r_bottom", "r_top", "half_height", "s", "thickness", "power", "iterations", "bailout", "width",
    "height", "spp", "max_depth", "shadows", "soft_k", "falloff", "ambient", "specular", "background",
    "exposure", "epsilon", "max_distance", "max_steps", "rotation_convention", "x", "y", "z",
];

/// Keys that a JSON path has to spell with care.
#[rustfmt::skip]
const ODD_KEYS: &[&str] = &[
    "", "a.b", "[0]", "0", "x\ny", " x", "X", "colour", "\"", "\\", "a\u{2028}b", "objects[0]", "😀",
    "camera.fov", "\u{1b}[2J", "a\"]", "\r",
];

#[rustfmt::skip]
const RENDER_KEYS: &[&str] = &[
    "width", "height", "spp", "max_depth", "shadows", "soft_k", "falloff", "ambient", "specular", "background",
    "exposure", "epsilon", "max_distance", "max_steps", "rotation_convention",
];

fn num(f: f64) -> Json {
    Json::Num(serde_json::to_string(&f).unwrap())
}

fn number() -> BoxedStrategy<Json> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    let in_range = prop_oneof![
        6 => prop::sample::select(NUMBERS).prop_map(|s| Json::Num(s.to_string())),
        4 => (-100.0..100.0f64).prop_map(num),
        2 => (0.0..=1.0f64).prop_map(num),
        1 => any::<i64>().prop_map(|n| Json::Num(n.to_string())),
        1 => any::<u64>().prop_map(|n| Json::Num(n.to_string())),
        1 => (POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO).prop_map(num),
        1 => "-?(0|[1-9][0-9]{0,40})(\\.[0-9]{1,20})?([eE][+-]?[0-9]{1,2})?".prop_map(Json::Num),
    ];
    // Rare: one of them anywhere makes the whole input malformed.
    let out_of_range = prop_oneof![
        prop::sample::select(OUT_OF_RANGE).prop_map(|s| Json::Num(s.to_string())),
        "[1-9][eE][3-9][0-9]{2,3}".prop_map(Json::Num),
    ];
    prop_oneof![200 => in_range, 1 => out_of_range].boxed()
}

fn string() -> BoxedStrategy<Json> {
    prop_oneof![
        4 => prop::sample::select(STRINGS).prop_map(|s| Json::Str(s.to_string())),
        2 => any::<String>().prop_map(Json::Str),
        1 => "[\\x00-\\x1f\\x7f\\u{80}-\\u{9f}\\u{2028}\\u{2029}]{1,4}".prop_map(Json::Str),
        1 => (1000..20_000usize).prop_map(|n| Json::Str("x".repeat(n))),
    ]
    .boxed()
}

fn key() -> BoxedStrategy<String> {
    prop_oneof![
        6 => prop::sample::select(KEYS).prop_map(str::to_string),
        2 => prop::sample::select(ODD_KEYS).prop_map(str::to_string),
        1 => any::<String>(),
    ]
    .boxed()
}

fn leaf() -> BoxedStrategy<Json> {
    prop_oneof![1 => Just(Json::Null), 1 => any::<bool>().prop_map(Json::Bool), 4 => number(), 2 => string()].boxed()
}

fn vec3() -> BoxedStrategy<Json> {
    let xyz = |(x, y, z)| Json::Obj(vec![("x".into(), x), ("y".into(), y), ("z".into(), z)]);
    prop_oneof![
        4 => prop::collection::vec(number(), 3).prop_map(Json::Arr),
        3 => (number(), number(), number()).prop_map(xyz),
        1 => prop::collection::vec(number(), 0..=5).prop_map(Json::Arr),
        1 => prop::collection::vec((prop::sample::select(&["x", "y", "z", "w", "X"][..]), number()), 0..=4)
            .prop_map(|e| Json::Obj(e.into_iter().map(|(k, v)| (k.to_string(), v)).collect())),
        1 => prop::collection::vec(leaf(), 3).prop_map(Json::Arr),
    ]
    .boxed()
}

fn json_value() -> BoxedStrategy<Json> {
    leaf()
        .prop_recursive(6, 64, 6, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 0..6).prop_map(Json::Arr),
                prop::collection::vec((key(), inner), 0..6).prop_map(Json::Obj),
            ]
        })
        .boxed()
}

/// Arrays or objects nested up to 200 deep (serde_json stops at 128).
fn deep() -> BoxedStrategy<Json> {
    (1..200usize, any::<bool>(), leaf())
        .prop_map(|(depth, arrays, mut j)| {
            for _ in 0..depth {
                j = if arrays { Json::Arr(vec![j]) } else { Json::Obj(vec![("camera".into(), j)]) };
            }
            j
        })
        .boxed()
}

/// An object with each of `keys` present with probability `presence`,
/// mostly with a value of the right type, and sometimes one arbitrary extra
/// entry.
fn record(keys: &'static [&'static str], presence: f64) -> BoxedStrategy<Json> {
    let fields: Vec<_> = keys
        .iter()
        .map(|k| prop::option::weighted(presence, value_for(k).prop_map(move |v| (k.to_string(), v))))
        .collect();
    (fields, prop::option::weighted(0.05, (key(), json_value())))
        .prop_map(|(fields, extra)| Json::Obj(fields.into_iter().flatten().chain(extra).collect()))
        .boxed()
}

fn value_for(key: &str) -> BoxedStrategy<Json> {
    let right = match key {
        "position" | "rotation" | "emission" | "color" | "normal" | "extents" | "background" => vec3(),
        "shadows" | "falloff" | "rotation_convention" => string(),
        _ => number(),
    };
    prop_oneof![6 => valid_for(key), 3 => right, 1 => plausible()].boxed()
}

/// A value that passes the field's own check, so that a generated scene
/// often gets as far as the next one.
fn valid_for(key: &str) -> BoxedStrategy<Json> {
    let int = |lo: u32, hi: u32| (lo..=hi).prop_map(|n| Json::Num(n.to_string())).boxed();
    let real = |lo: f64, hi: f64| (lo..hi).prop_map(num).boxed();
    let vec = |lo: f64, hi: f64| prop::collection::vec((lo..hi).prop_map(num), 3).prop_map(Json::Arr).boxed();
    let name = |names: &'static [&'static str]| prop::sample::select(names).prop_map(|n| Json::Str(n.into())).boxed();
    match key {
        "fov" => real(1.0, 179.0),
        "color" => vec(0.0, 1.0),
        "emission" | "background" | "extents" => vec(0.01, 10.0),
        "position" | "rotation" | "normal" => vec(-10.0, 10.0),
        "reflection" => real(0.0, 1.0),
        "width" | "height" => int(1, 512),
        "spp" => int(1, 4),
        "max_depth" => int(0, 5),
        "max_steps" | "iterations" => int(1, 1000),
        "power" => real(2.0, 32.0),
        "bailout" => real(2.0, 100.0),
        "epsilon" => real(1e-6, 0.1),
        "displacement" => real(-10.0, 10.0),
        "shadows" => name(&["none", "hard", "soft"]),
        "falloff" => name(&["none", "linear", "quadratic"]),
        "rotation_convention" => name(&["course", "sphere"]),
        _ => real(0.01, 10.0),
    }
}

fn plausible() -> BoxedStrategy<Json> {
    prop_oneof![5 => number(), 4 => vec3(), 1 => string(), 1 => leaf()].boxed()
}

fn params(kind: usize) -> BoxedStrategy<Json> {
    const PARAMS: [&[&str]; 8] = [
        &["radius"],
        &["normal", "displacement"],
        &["extents"],
        &["r1", "r2"],
        &["r_bottom", "r_top", "half_height"],
        &["s"],
        &["extents", "thickness"],
        &["power", "iterations", "bailout"],
    ];
    let fields = record(PARAMS[kind.min(7)], 0.95);
    prop_oneof![8 => fields, 1 => prop::collection::vec(number(), 0..=4).prop_map(Json::Arr), 1 => leaf()].boxed()
}

fn object() -> BoxedStrategy<Json> {
    let kind = (0..10usize).prop_flat_map(|k| {
        let name = prop::sample::select(STRINGS).prop_map(|s| Json::Str(s.to_string()));
        let kind = if k < 8 { Just(Json::Str(sphere::sdf::KINDS[k].to_string())).boxed() } else { name.boxed() };
        (kind, prop::option::weighted(0.9, params(k)))
    });
    (kind, record(&["position", "rotation", "reflection", "shininess", "color"], 0.8))
        .prop_map(|((kind, params), fields)| {
            let Json::Obj(mut entries) = fields else { unreachable!() };
            entries.insert(0, ("kind".into(), kind));
            entries.extend(params.map(|p| ("params".to_string(), p)));
            Json::Obj(entries)
        })
        .boxed()
}

/// Scenes built from the format's own keys, so that generated values get
/// past the first checks.
fn scene_shaped() -> BoxedStrategy<Json> {
    let camera = record(&["fov", "position", "rotation"], 0.95);
    let light = record(&["position", "emission"], 0.95);
    let one = |l| vec![("pointlight".to_string(), l)];
    let many = |ls| vec![("pointlights".to_string(), Json::Arr(ls))];
    let lights = prop_oneof![
        3 => light.clone().prop_map(one),
        3 => prop::collection::vec(light.clone(), 0..3).prop_map(many),
        1 => Just(Vec::new()),
        1 => (light.clone(), light).prop_map(move |(a, b)| [one(a), many(vec![b])].concat()),
    ];
    let objects = prop::collection::vec(object(), 0..4).prop_map(Json::Arr);
    let render = record(RENDER_KEYS, 0.3);
    (
        prop::option::weighted(0.95, camera),
        lights,
        prop::option::weighted(0.95, objects),
        prop::option::weighted(0.5, render),
    )
        .prop_map(|(camera, lights, objects, render)| {
            let mut entries = Vec::new();
            entries.extend(camera.map(|c| ("camera".to_string(), c)));
            entries.extend(lights);
            entries.extend(objects.map(|o| ("objects".to_string(), o)));
            entries.extend(render.map(|r| ("render".to_string(), r)));
            Json::Obj(entries)
        })
        .boxed()
}

fn arbitrary_json() -> BoxedStrategy<String> {
    prop_oneof![3 => json_value(), 1 => deep(), 4 => scene_shaped()].prop_map(|j| j.text()).boxed()
}

struct RealScene {
    text: String,
    tree: Json,
}

/// Every `scenes/*.json`, and the course scenes beside the project if present.
fn real_scenes() -> &'static [RealScene] {
    static SCENES: OnceLock<Vec<RealScene>> = OnceLock::new();
    SCENES.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = json_files(&root.join("scenes"));
        assert!(files.len() >= 5, "the real scenes are missing from scenes/");
        files.extend(json_files(&root.join("../shared/course")));
        files
            .into_iter()
            .map(|path| {
                let text = std::fs::read_to_string(&path).unwrap();
                let value: Value = serde_json::from_str(&text).unwrap();
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                assert_eq!(check(&text, &name), Ok(Verdict::Ok), "{name} does not load");
                RealScene { text, tree: Json::from_value(&value) }
            })
            .collect()
    })
}

fn json_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> =
        entries.map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "json")).collect();
    files.sort();
    files
}

#[derive(Clone, Debug)]
enum Edit {
    Replace(Json),
    Delete,
    Insert(String, Json),
    /// The same content as another type: `1` → `"1"`, `[a, b]` → `{"x": a, "y": b}`.
    Retype,
    /// The node `n` more times beside itself (a duplicate key in an object).
    Repeat(usize),
}

fn edit() -> BoxedStrategy<Edit> {
    let value = prop_oneof![4 => number(), 2 => string(), 2 => vec3(), 1 => leaf(), 1 => json_value()].boxed();
    prop_oneof![
        5 => value.clone().prop_map(Edit::Replace),
        2 => Just(Edit::Delete),
        2 => (key(), value).prop_map(|(k, v)| Edit::Insert(k, v)),
        2 => Just(Edit::Retype),
        1 => prop_oneof![1..4usize, 1..500usize].prop_map(Edit::Repeat),
    ]
    .boxed()
}

fn apply(root: &mut Json, path: &[usize], edit: &Edit) {
    match edit {
        Edit::Replace(v) => *root.at(path) = v.clone(),
        Edit::Insert(k, v) => match root.at(path) {
            Json::Obj(entries) => entries.push((k.clone(), v.clone())),
            Json::Arr(items) => items.push(v.clone()),
            other => *other = Json::Arr(vec![other.clone(), v.clone()]),
        },
        Edit::Retype => {
            let node = root.at(path);
            *node = match std::mem::replace(node, Json::Null) {
                Json::Null => Json::Bool(false),
                Json::Bool(b) => Json::Num(if b { "1" } else { "0" }.into()),
                Json::Num(n) => Json::Str(n),
                Json::Str(s) if serde_json::from_str::<serde_json::Number>(&s).is_ok() => Json::Num(s),
                Json::Str(s) => Json::Arr(vec![Json::Str(s)]),
                Json::Arr(items) => Json::Obj(
                    items
                        .into_iter()
                        .enumerate()
                        .map(|(i, v)| (["x", "y", "z"].get(i).map_or_else(|| i.to_string(), |k| k.to_string()), v))
                        .collect(),
                ),
                Json::Obj(entries) => Json::Arr(entries.into_iter().map(|(_, v)| v).collect()),
            };
        }
        Edit::Delete | Edit::Repeat(_) => {
            let Some((&i, parent_path)) = path.split_last() else {
                *root = if matches!(edit, Edit::Delete) { Json::Null } else { Json::Arr(vec![root.clone(); 2]) };
                return;
            };
            match (root.at(parent_path), edit) {
                (Json::Arr(items), Edit::Delete) => drop(items.remove(i)),
                (Json::Obj(entries), Edit::Delete) => drop(entries.remove(i)),
                (Json::Arr(items), Edit::Repeat(n)) => {
                    let copies = vec![items[i].clone(); *n];
                    items.splice(i..i, copies);
                }
                (Json::Obj(entries), Edit::Repeat(_)) => {
                    let copy = entries[i].clone();
                    entries.push(copy);
                }
                _ => unreachable!("a parent is an array or an object"),
            }
        }
    }
}

/// A real scene with one to three edits, each at a node picked at random.
fn edited_scene() -> BoxedStrategy<String> {
    (any::<Index>(), prop::collection::vec((any::<Index>(), edit()), 1..=3))
        .prop_map(|(scene, edits)| {
            let scenes = real_scenes();
            let mut tree = scenes[scene.index(scenes.len())].tree.clone();
            for (at, edit) in &edits {
                let mut paths = Vec::new();
                tree.paths(&mut Vec::new(), &mut paths);
                apply(&mut tree, &paths[at.index(paths.len())], edit);
            }
            tree.text()
        })
        .boxed()
}

#[derive(Clone, Debug)]
enum ByteEdit {
    Truncate(Index),
    Set(Index, u8),
    FlipBit(Index, u8),
    Delete(Index, usize),
    Insert(Index, Vec<u8>),
    /// Bytes of another real scene.
    Splice(Index, Index, Index, usize),
}

/// Bytes that matter to the JSON grammar, and invalid UTF-8.
const BYTES: &[u8] = b"{}[]\",:\\-+.eE0123456789 \n\r\tnultrfasxyz\x00\x7f\xff\xc3\xa9\xe2\x80\xa8";

fn byte() -> BoxedStrategy<u8> {
    prop_oneof![3 => prop::sample::select(BYTES), 1 => any::<u8>()].boxed()
}

fn byte_edit() -> BoxedStrategy<ByteEdit> {
    prop_oneof![
        1 => any::<Index>().prop_map(ByteEdit::Truncate),
        4 => (any::<Index>(), byte()).prop_map(|(i, b)| ByteEdit::Set(i, b)),
        2 => (any::<Index>(), 0..8u8).prop_map(|(i, b)| ByteEdit::FlipBit(i, b)),
        2 => (any::<Index>(), 1..64usize).prop_map(|(i, n)| ByteEdit::Delete(i, n)),
        2 => (any::<Index>(), prop::collection::vec(byte(), 1..16)).prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => (any::<Index>(), any::<Index>(), any::<Index>(), 1..200usize)
            .prop_map(|(at, scene, from, n)| ByteEdit::Splice(at, scene, from, n)),
    ]
    .boxed()
}

fn apply_bytes(bytes: &mut Vec<u8>, edit: &ByteEdit) {
    let len = bytes.len();
    let pos = |i: &Index| if len == 0 { 0 } else { i.index(len) };
    match edit {
        ByteEdit::Truncate(i) => bytes.truncate(pos(i)),
        ByteEdit::Set(i, b) if len > 0 => bytes[pos(i)] = *b,
        ByteEdit::FlipBit(i, bit) if len > 0 => bytes[pos(i)] ^= 1 << bit,
        ByteEdit::Delete(i, n) => drop(bytes.drain(pos(i)..(pos(i) + n).min(len))),
        ByteEdit::Insert(i, new) => drop(bytes.splice(pos(i)..pos(i), new.iter().copied())),
        ByteEdit::Splice(at, scene, from, n) => {
            let scenes = real_scenes();
            let other = scenes[scene.index(scenes.len())].text.as_bytes();
            let start = from.index(other.len());
            let piece = &other[start..(start + n).min(other.len())];
            bytes.splice(pos(at)..pos(at), piece.iter().copied());
        }
        ByteEdit::Set(..) | ByteEdit::FlipBit(..) => {}
    }
}

/// The text of a real scene with byte-level damage, or random bytes; as
/// lossy UTF-8 since `from_json` takes a `&str`.
fn damaged_text() -> BoxedStrategy<String> {
    let damaged = (any::<Index>(), prop::collection::vec(byte_edit(), 1..=4)).prop_map(|(scene, edits)| {
        let scenes = real_scenes();
        let mut bytes = scenes[scene.index(scenes.len())].text.clone().into_bytes();
        for edit in &edits {
            apply_bytes(&mut bytes, edit);
        }
        bytes
    });
    prop_oneof![
        8 => damaged,
        1 => prop::collection::vec(any::<u8>(), 0..256),
        1 => prop::collection::vec(byte(), 0..256),
    ]
    .prop_map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
    .boxed()
}

// ---------------------------------------------------------------------------
// The passes.

#[derive(Default)]
struct Tally {
    inputs: u64,
    ok: u64,
    json: u64,
    invalid: u64,
    bytes: u64,
    slowest: Duration,
}

fn fuzz(name: &str, short_cases: u32, seed: u64, strategy: BoxedStrategy<String>) {
    let long = std::env::var("SPHERE_FUZZ_CASES").ok().map(|n| n.parse::<u32>().expect("SPHERE_FUZZ_CASES: a count"));
    let seed = match std::env::var("SPHERE_FUZZ_SEED") {
        Ok(s) => s.parse().expect("SPHERE_FUZZ_SEED: a number"),
        // A long pass explores new inputs each run; the short one is repeatable.
        Err(_) if long.is_some() => {
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64 ^ seed
        }
        Err(_) => seed,
    };
    let config = Config {
        cases: long.unwrap_or(short_cases),
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    };
    let tally = RefCell::new(Tally::default());
    let start = Instant::now();
    let result = TestRunner::new(config).run(&strategy, |text| {
        let begin = Instant::now();
        let verdict = check(&text, FILE).map_err(|why| {
            let shown = if text.len() > 2000 {
                format!("{}... ({} bytes)", &text[..text.floor_char_boundary(2000)], text.len())
            } else {
                text.clone()
            };
            TestCaseError::fail(format!("{why}\ninput: {shown:?}"))
        })?;
        let mut t = tally.borrow_mut();
        t.slowest = t.slowest.max(begin.elapsed());
        t.inputs += 1;
        t.bytes += text.len() as u64;
        match verdict {
            Verdict::Ok => t.ok += 1,
            Verdict::Json(_) => t.json += 1,
            Verdict::Invalid(_) => t.invalid += 1,
        }
        Ok(())
    });
    let t = tally.into_inner();
    eprintln!(
        "fuzz_parse {name}: seed {seed}, {} inputs ({} ok, {} malformed JSON, {} invalid), {:.1} MB, {:.1} s, \
         slowest check {:?}",
        t.inputs,
        t.ok,
        t.json,
        t.invalid,
        t.bytes as f64 / 1e6,
        start.elapsed().as_secs_f64(),
        t.slowest,
    );
    if let Err(e) = result {
        panic!("{name} (seed {seed}): {e}\nAdd the input to tests/corpus/parse/ once it is fixed.");
    }
}

#[test]
fn fuzz_arbitrary_json() {
    fuzz("arbitrary JSON", 2000, 1, arbitrary_json());
}

#[test]
fn fuzz_edited_scenes() {
    fuzz("edited scenes", 2000, 2, edited_scene());
}

#[test]
fn fuzz_damaged_text() {
    fuzz("damaged text", 2000, 3, damaged_text());
}

// ---------------------------------------------------------------------------
// Requests for absurd amounts of memory, the corpus, and the oracle itself.

const LIGHT: &str = r#""pointlight": {"position": [3, 5, -3], "emission": [6, 6, 6]}"#;

/// A valid scene with these `objects`, and `extra` spliced in after them.
fn scene_with(objects: &str, extra: &str) -> String {
    format!(r#"{{"camera": {{"fov": 40, "position": [0, 1, -6]}}, {LIGHT}, "objects": {objects}{extra}}}"#)
}

fn expect_invalid(text: &str, path: &str) {
    match check(text, FILE) {
        Ok(Verdict::Invalid(message)) => {
            assert!(message.starts_with(&format!("{FILE}: {path}: ")), "wrong place: {message}\ninput: {text}")
        }
        other => panic!("expected an error at {path}, got {other:?}\ninput: {text}"),
    }
}

#[test]
fn absurd_requests_are_refused_before_allocating() {
    let bulb = r#"[{"kind": "mandelbulb", "position": [0, 0, 0], "params": {"iterations": 1e9}}]"#;
    let cases = [
        (scene_with("[]", r#", "render": {"width": 1e12}"#), "render.width"),
        (scene_with("[]", r#", "render": {"width": 1000000, "height": 1000000}"#), "render.width"),
        (scene_with("[]", r#", "render": {"width": 1, "height": 1000000000000}"#), "render.height"),
        (scene_with("[]", r#", "render": {"width": 4294967297}"#), "render.width"),
        (scene_with("[]", r#", "render": {"spp": 1e9}"#), "render.spp"),
        (scene_with("[]", r#", "render": {"max_steps": 1e12}"#), "render.max_steps"),
        (scene_with("[]", r#", "render": {"max_depth": 1000000000}"#), "render.max_depth"),
        (scene_with("1000000000", ""), "objects"),
        (scene_with("[]", "").replace(LIGHT, r#""pointlights": 1e9"#), "pointlights"),
        (scene_with(bulb, ""), "objects[0].params.iterations"),
    ];
    for (text, path) in &cases {
        expect_invalid(text, path);
    }
    // 32768 x 32768 is within the per-side limit (whether a whole film of
    // it fits is the render's question), and the loader allocates nothing
    // for it.
    let text = scene_with("[]", r#", "render": {"width": 32768, "height": 32768}"#);
    assert_eq!(check(&text, FILE), Ok(Verdict::Ok));
}

#[test]
fn many_objects_load_within_bounds() {
    let object = r#"{"kind": "sphere", "position": [0, 0, 5], "params": {"radius": 1}}"#;
    let text = scene_with(&format!("[{}]", vec![object; 20_000].join(",")), "");
    assert_eq!(check(&text, FILE), Ok(Verdict::Ok));
}

#[test]
fn allocation_guard_sees_large_allocations() {
    let ((), largest, peak) = measure(|| drop(std::hint::black_box(vec![0u8; MAX_ALLOCATION + 1])));
    assert!(largest > MAX_ALLOCATION && peak > MAX_ALLOCATION, "{largest} {peak}");
    let ((), largest, _) = measure(|| ());
    assert_eq!(largest, 0);
}

#[test]
fn oracle_rejects_bad_errors() {
    let text = scene_with("[]", "");
    let invalid = |path: &str, message: &str| Error::Invalid {
        file: FILE.to_string(),
        path: path.to_string(),
        message: message.to_string(),
    };
    let bad = [
        invalid("objects[0]", "must be an object, got null"),
        invalid("camera.fov", "must be > 0, got -1"),
        invalid("camera", "must be a number, got a string"),
        invalid("camera.position", "missing required field"),
        invalid("camera", "two\nlines"),
        invalid("", "must be > 0, got 1"),
        invalid("camera..fov", "must be > 0, got 40"),
        invalid("[\"camera\"].fov", "must be > 0, got 40"),
        Error::Invalid { file: "other.json".into(), path: "camera.fov".into(), message: "must be > 0, got 40".into() },
        Error::Json { file: FILE.into(), line: 1, column: 1, message: "expected value".into() },
    ];
    for e in &bad {
        assert!(check_error(e, &text, FILE).is_err(), "the oracle accepts {e:?}");
    }
    let good = [
        invalid("camera.fov", "must be > 0, got 40"),
        invalid("camera.rotation", "missing required field"),
        invalid("objects", "must be an array, got an array"),
    ];
    for e in &good {
        assert_eq!(check_error(e, &text, FILE), Ok(()), "{e:?}");
    }
    let odd = r#"{"a.b": {"": [1, {"x\ny": 2}]}}"#;
    let steps = parse_path(r#"["a.b"][""][1]["x\ny"]"#).unwrap();
    assert_eq!(resolve(&serde_json::from_str(odd).unwrap(), &steps).unwrap(), 2);
}

/// Every file in `tests/corpus/parse/`: `ok-*.json` must load, `err-*.json`
/// must be refused with exactly the message in `err-*.expected`.
#[test]
fn corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/parse");
    let mut failures = Vec::new();
    let (mut ok, mut err) = (0, 0);
    for entry in std::fs::read_dir(&dir).expect("tests/corpus/parse/") {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".json") else {
            let orphan = name.strip_suffix(".expected").is_none_or(|s| !dir.join(format!("{s}.json")).exists());
            if orphan {
                failures.push(format!("{name}: not a corpus file (*.json, or an *.expected beside its .json)"));
            }
            continue;
        };
        let bytes = std::fs::read(&path).unwrap();
        if bytes.len() > 4096 {
            failures.push(format!("{name}: {} bytes; keep corpus files under 4 KiB", bytes.len()));
        }
        let text = String::from_utf8_lossy(&bytes);
        let verdict = match check(&text, &name) {
            Ok(v) => v,
            Err(why) => {
                failures.push(format!("{name}: {why}"));
                continue;
            }
        };
        if stem.starts_with("ok-") {
            ok += 1;
            if verdict != Verdict::Ok {
                failures.push(format!("{name}: refused: {verdict:?}"));
            }
        } else if stem.starts_with("err-") {
            err += 1;
            let expected = std::fs::read_to_string(dir.join(format!("{stem}.expected")))
                .map(|s| s.trim_end_matches('\n').to_string())
                .unwrap_or_else(|_| format!("({stem}.expected is missing)"));
            let got = match verdict {
                Verdict::Ok => "(accepted)".to_string(),
                Verdict::Json(m) | Verdict::Invalid(m) => m,
            };
            if got != expected {
                failures.push(format!("{name}:\n  expected {expected}\n  got      {got}"));
            }
        } else {
            failures.push(format!("{name}: name it ok-*.json or err-*.json"));
        }
    }
    assert!(ok >= 5 && err >= 40, "the corpus is incomplete: {ok} ok, {err} err files");
    assert!(failures.is_empty(), "{} corpus failures:\n{}", failures.len(), failures.join("\n"));
}
