//! `sphere info`: what a scene contains, in words.

use crate::instance::Instance;
use crate::scene::Scene;
use crate::sdf::KINDS;
use crate::settings::Shadows;
use glam::DVec3;
use std::fmt::Write;

/// A multi-line description of the scene: objects by kind, lights, bounds
/// and the features it uses.
pub fn describe(scene: &Scene) -> String {
    let mut out = String::new();
    let s = &scene.settings;
    // Objects of each kind, by the kind's name, in the order of `KINDS`.
    let counts: Vec<(&str, usize)> =
        KINDS.iter().map(|&kind| (kind, scene.objects.iter().filter(|o| o.shape.kind() == kind).count())).collect();
    let count = |kind: &str| counts.iter().find(|(k, _)| *k == kind).map_or(0, |&(_, n)| n);
    let _ = writeln!(out, "objects: {}", scene.objects.len());
    for &(kind, n) in &counts {
        if n > 0 {
            let _ = writeln!(out, "  {kind}: {n}");
        }
    }
    let _ = writeln!(out, "lights: {}", scene.lights.len());
    for l in &scene.lights {
        let _ = writeln!(out, "  point light at {} emission {}", v(l.position), v(l.emission));
    }
    let c = &scene.camera;
    let _ = writeln!(out, "camera: at {} rotation {} fov {}°", v(c.position), v(c.rotation), c.fov);

    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for o in &scene.objects {
        if let Some(r) = o.shape.bounding_radius() {
            lo = lo.min(o.position - r);
            hi = hi.max(o.position + r);
        }
    }
    let planes = scene.objects.iter().filter(|o| o.shape.bounding_radius().is_none()).count();
    if lo.x.is_finite() {
        let _ = write!(out, "bounds of the bounded objects: {} to {}", v(lo), v(hi));
        let _ =
            writeln!(out, "{}", if planes > 0 { format!(" (plus {planes} unbounded planes)") } else { String::new() });
    } else if planes > 0 {
        let _ = writeln!(out, "bounds: only unbounded planes");
    }

    let mut features = Vec::new();
    let reflective = scene.objects.iter().filter(|o| o.material.reflection > 0.0).count();
    if reflective > 0 {
        features.push(format!("reflections ({reflective} objects, depth {})", s.max_depth));
    }
    features.push(match s.shadows {
        Shadows::None => "no shadows".to_string(),
        Shadows::Hard => "hard shadows".to_string(),
        Shadows::Soft { k } => format!("soft shadows (k = {k})"),
    });
    let rotated = scene.objects.iter().filter(|o| o.rotation != DVec3::ZERO).count();
    if rotated > 0 {
        features.push(format!("rotated objects: {rotated}"));
    }
    if count("mandelbulb") > 0 {
        features.push("fractal distance estimator (mandelbulb)".to_string());
    }
    if s.spp > 1 {
        features.push(format!("supersampling {0}x{0}", s.spp));
    }
    let _ = writeln!(out, "features: {}", features.join(", "));
    specialization(scene, &counts, &mut out);
    let _ = writeln!(
        out,
        "render: {}x{}, spp {}x{}, falloff {}, rotation convention {}, epsilon {}, max distance {}, max steps {}, stepping {}",
        s.width,
        s.height,
        s.spp,
        s.spp,
        s.falloff.name(),
        s.rotation_convention.name(),
        s.epsilon,
        s.max_distance,
        s.max_steps,
        s.stepping.name()
    );
    out
}

/// What the `simd` engine leaves out for this scene, decided once before
/// the pixel loop (each line says what the engine does; nothing is listed
/// that it does not do).
fn specialization(scene: &Scene, counts: &[(&str, usize)], out: &mut String) {
    let s = &scene.settings;
    let _ = writeln!(out, "specialization (simd engine; --no-specialization turns it off, same image):");
    let present: Vec<&str> = counts.iter().filter(|(_, n)| *n > 0).map(|&(k, _)| k).collect();
    let _ = writeln!(
        out,
        "  shape kinds evaluated: {} (each object dispatches to its own kind; the others never run)",
        if present.is_empty() { "none".to_string() } else { present.join(", ") }
    );
    let specialized: Vec<_> =
        scene.objects.iter().map(|o| Instance::skipping_identity(o.shape.clone(), o, s.rotation_convention)).collect();
    let identity = specialized.iter().filter(|i| i.to_local.is_none()).count();
    let _ = writeln!(out, "  rotation skipped (identity): {identity} of {} objects", scene.objects.len());
    let planes = specialized.iter().filter(|i| i.half_space().is_some()).count();
    if planes > 0 {
        let axis = specialized.iter().filter(|i| i.is_axis_plane()).count();
        let _ = writeln!(
            out,
            "  planes in the cheap form (unrotated, a coordinate axis for normal: one coordinate less the displacement): {axis} of {planes}"
        );
    }
    let reflective = scene.objects.iter().filter(|o| o.material.reflection > 0.0).count();
    let _ = writeln!(
        out,
        "  reflection rays: {}",
        if reflective == 0 || s.max_depth == 0 {
            "none (no material reflects, or max depth 0)".to_string()
        } else {
            format!("only from the {reflective} reflective objects, up to depth {}", s.max_depth)
        }
    );
    let _ = writeln!(
        out,
        "  shadow rays: {}",
        match (s.shadows, scene.lights.is_empty()) {
            (Shadows::None, _) => "none (shadows off)",
            (_, true) => "none (no lights)",
            _ => "only toward lights in front of the surface (n·l > 0)",
        }
    );
    let _ = writeln!(
        out,
        "  specular term: {}",
        if s.specular == 0.0 { "left out (specular coefficient 0)" } else { "evaluated (specular coefficient > 0)" }
    );
    let bounded = scene.objects.iter().filter(|o| o.shape.bounding_radius().is_some()).count();
    let planes = crate::engine::plane_culling(scene);
    let _ = writeln!(
        out,
        "  culling (default {}): {bounded} bounding balls in a hierarchy, {} half-spaces (planes){}",
        crate::engine::Culling::DEFAULT.name(),
        planes.planes,
        match (planes.planes, planes.tree) {
            (0, _) => "",
            (_, true) => " in a tree of groups of similar normals",
            (_, false) => " tested one by one",
        }
    );
    if planes.walls > 0 {
        let _ = writeln!(
            out,
            "  segments end at the first of {} planes around the camera a ray heads toward (walls)",
            planes.walls
        );
    }
}

/// What [`describe`] says, as JSON: for `sphere info --json` and the Python
/// API's `Scene.info()`.
pub fn summary(scene: &Scene) -> serde_json::Value {
    use serde_json::json;
    let kinds: serde_json::Map<String, serde_json::Value> = KINDS
        .iter()
        .map(|&kind| (kind.to_string(), scene.objects.iter().filter(|o| o.shape.kind() == kind).count().into()))
        .collect();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for o in &scene.objects {
        if let Some(r) = o.shape.bounding_radius() {
            lo = lo.min(o.position - r);
            hi = hi.max(o.position + r);
        }
    }
    let bounds = if lo.x.is_finite() { json!({"min": lo.to_array(), "max": hi.to_array()}) } else { json!(null) };
    let planes = crate::engine::plane_culling(scene);
    let c = &scene.camera;
    json!({
        "objects": scene.objects.len(),
        "kinds": kinds,
        "lights": scene.lights.iter().map(|l| json!({
            "position": l.position.to_array(),
            "emission": l.emission.to_array(),
        })).collect::<Vec<_>>(),
        "camera": {"position": c.position.to_array(), "rotation": c.rotation.to_array(), "fov": c.fov},
        "bounds": bounds,
        "unbounded_planes": scene.objects.iter().filter(|o| o.shape.bounding_radius().is_none()).count(),
        "reflective_objects": scene.objects.iter().filter(|o| o.material.reflection > 0.0).count(),
        "rotated_objects": scene.objects.iter().filter(|o| o.rotation != DVec3::ZERO).count(),
        "plane_culling": {"planes": planes.planes, "tree": planes.tree, "walls": planes.walls},
        "settings": scene.settings.to_json(),
    })
}

fn v(p: DVec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// Which SIMD path the `simd` engine takes on this CPU, and why.
pub fn cpu() -> String {
    let isa = crate::simd::Isa::choose();
    let (f32s, f64s) = isa.lanes();
    let mut features = Vec::new();
    #[cfg(target_arch = "x86_64")]
    for (name, present) in [
        ("sse2", std::arch::is_x86_feature_detected!("sse2")),
        ("avx2", std::arch::is_x86_feature_detected!("avx2")),
        ("fma", std::arch::is_x86_feature_detected!("fma")),
        ("avx512f", std::arch::is_x86_feature_detected!("avx512f")),
        ("avx512vl", std::arch::is_x86_feature_detected!("avx512vl")),
        ("avx512dq", std::arch::is_x86_feature_detected!("avx512dq")),
    ] {
        features.push(format!("{name}{}", if present { "" } else { " (absent)" }));
    }
    let forced = std::env::var("SPHERE_ISA").map(|v| format!(" (SPHERE_ISA={v})")).unwrap_or_default();
    format!(
        "simd path: {}{forced}\npacket lanes: {f32s} for f32, {f64s} for f64\ncpu features: {}\nthreads: {}\n",
        isa.name(),
        features.join(", "),
        rayon::current_num_threads()
    )
}

/// The engines, as JSON: name, one-line summary, whether it takes a culling
/// mode; the first is the default (`sphere engines --json`, Python's
/// `sphere.engines()`).
pub fn engines() -> serde_json::Value {
    let mut all: Vec<_> = crate::engine::engines()
        .iter()
        .map(|e| serde_json::json!({"name": e.name(), "summary": e.summary(), "culls": e.culls()}))
        .collect();
    if let Some(i) = all.iter().position(|e| e["name"] == crate::engine::DEFAULT_ENGINE) {
        let default = all.remove(i);
        all.insert(0, default);
    }
    serde_json::Value::Array(all)
}

#[cfg(test)]
mod tests {
    /// `sphere engines --json` (and `sphere --help`) list every engine once,
    /// the default first, each with a summary a user can choose by; the simd
    /// engine's names the instruction sets it chooses between at run time.
    #[test]
    fn engines_are_listed_once_with_what_they_do() {
        let listed = super::engines();
        let listed = listed.as_array().expect("a JSON array");
        let mut names: Vec<&str> = listed.iter().map(|e| e["name"].as_str().expect("a name")).collect();
        assert_eq!(names[0], crate::engine::DEFAULT_ENGINE, "the default first");
        names.sort();
        names.dedup();
        assert_eq!(names.len(), crate::engine::engines().len(), "every engine, once");
        for e in listed {
            let summary = e["summary"].as_str().expect("a summary");
            assert!(summary.split_whitespace().count() >= 5, "{e}: a summary says what the engine does");
        }
        let simd = listed.iter().find(|e| e["name"] == "simd").expect("the simd engine");
        for isa in ["AVX-512", "AVX2", "portable"] {
            assert!(simd["summary"].as_str().unwrap().contains(isa), "{simd}: names {isa}");
        }
    }
}
