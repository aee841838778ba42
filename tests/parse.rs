//! The scene loader: what it accepts, the defaults it fills in, and the
//! JSON path it names for each kind of bad input.

use sphere::Scene;
use sphere::sdf::Shape;
use sphere::settings::{Falloff, Shadows};

const OBJECT: &str = r#"{"kind": "sphere", "position": {"x": 0, "y": 0, "z": 5}, "rotation": {"x": 0, "y": 0, "z": 0},
    "reflection": 0.5, "shininess": 15, "color": {"x": 1, "y": 0, "z": 0}, "params": {"radius": 1}}"#;

/// A valid scene with `objects` spliced in.
fn scene_with(objects: &str) -> String {
    format!(
        r#"{{"camera": {{"fov": 30, "position": {{"x": 0, "y": 0, "z": 0}}, "rotation": {{"x": 0, "y": 0, "z": 0}}}},
           "pointlight": {{"position": {{"x": 0, "y": 100, "z": 0}}, "emission": {{"x": 200, "y": 200, "z": 200}}}},
           "objects": [{objects}]}}"#
    )
}

fn error_of(json: &str) -> String {
    match Scene::from_json(json, "test.json") {
        Ok(_) => panic!("accepted bad input: {json}"),
        Err(e) => e.to_string(),
    }
}

fn object_error(object: &str) -> String {
    error_of(&scene_with(&format!("{OBJECT}, {object}")))
}

#[test]
fn course_style_scene_loads_with_defaults() {
    let s = Scene::from_json(&scene_with(OBJECT), "test.json").unwrap();
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.camera.fov, 30.0);
    assert_eq!(s.objects[0].shape, Shape::Sphere(sphere::sdf::Sphere { radius: 1.0 }));
    assert_eq!(s.objects[0].material.reflection, 0.5);
    let d = sphere::Settings::default();
    assert_eq!(s.settings, d);
    assert_eq!((d.width, d.height, d.spp, d.max_depth), (1000, 500, 1, 3));
    assert_eq!(d.shadows, Shadows::Hard);
    assert_eq!(d.falloff, Falloff::Linear);
}

#[test]
fn arrays_lists_and_render_block() {
    let json = r#"{"camera": {"fov": 45, "position": [0, 1, 2]},
        "pointlights": [{"position": [0, 5, 0], "emission": [1, 2, 3]}, {"position": [1, 5, 0], "emission": [1, 1, 1]}],
        "objects": [
          {"kind": "cone", "position": [0, 0, 5], "color": [0.5, 0.5, 0.5], "params": [1, 0.5, 2]},
          {"kind": "cone", "position": [0, 0, 5], "params": {"r_bottom": 1, "r_top": 0.5, "half_height": 2}},
          {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 2, 0], "displacement": -3}},
          {"kind": "mandelbulb", "position": [0, 0, 5], "params": {}},
          {"kind": "mandelbulb", "position": [0, 0, 5]}
        ],
        "render": {"width": 64, "height": 32, "spp": 3, "shadows": "soft", "soft_k": 8, "falloff": "quadratic",
                   "rotation_convention": "sphere", "background": [0.1, 0.2, 0.3]}}"#;
    let s = Scene::from_json(json, "t.json").unwrap();
    assert_eq!(s.camera.position, glam::DVec3::new(0.0, 1.0, 2.0));
    assert_eq!(s.camera.rotation, glam::DVec3::ZERO);
    assert_eq!(s.lights.len(), 2);
    assert_eq!(s.lights[0].emission, glam::DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.objects[0].shape, s.objects[1].shape);
    match &s.objects[0].shape {
        Shape::Cone(c) => assert_eq!((c.bottom_radius, c.top_radius, c.half_height), (1.0, 0.5, 2.0)),
        other => panic!("{other:?}"),
    }
    match &s.objects[2].shape {
        Shape::Plane(p) => assert_eq!((p.normal, p.displacement), (glam::DVec3::Y, -3.0)),
        other => panic!("{other:?}"),
    }
    assert_eq!(s.objects[3].shape, s.objects[4].shape);
    assert_eq!(s.objects[3].shape, Shape::Mandelbulb(sphere::sdf::Mandelbulb::default()));
    assert_eq!(s.objects[1].material.color, glam::DVec3::splat(0.8));
    assert_eq!(s.settings.shadows, Shadows::Soft { k: 8.0 });
    assert_eq!(s.settings.falloff, Falloff::Quadratic);
    assert_eq!((s.settings.width, s.settings.height, s.settings.spp), (64, 32, 3));
    assert_eq!(s.settings.rotation_convention, sphere::rotation::RotationConvention::Sphere);
}

#[test]
fn malformed_json_names_line_and_column() {
    let e = error_of("{\n  \"camera\": {\"fov\": 30,,}\n}");
    assert!(e.starts_with("test.json:2:"), "{e}");
    assert!(e.contains("malformed JSON"), "{e}");
    let e = error_of(r#"{"camera": {"fov": NaN}}"#);
    assert!(e.contains("malformed JSON"), "{e}");
    let e = error_of(r#"{"camera": {"fov": 1e999}}"#);
    assert!(e.contains("malformed JSON") && e.contains("out of range"), "{e}");
    let e = error_of("");
    assert!(e.contains("malformed JSON"), "{e}");
}

#[test]
fn unknown_kind() {
    let e = object_error(r#"{"kind": "cylinder", "position": [0, 0, 0], "params": {}}"#);
    assert!(e.starts_with("test.json: objects[1].kind: unknown kind \"cylinder\""), "{e}");
}

#[test]
fn missing_fields() {
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "params": {}}"#);
    assert_eq!(e, "test.json: objects[1].params.radius: missing required field");
    let e = object_error(r#"{"kind": "sphere", "params": {"radius": 1}}"#);
    assert_eq!(e, "test.json: objects[1].position: missing required field");
    let e = error_of(r#"{"camera": {"fov": 30, "position": [0,0,0]}, "objects": []}"#);
    assert!(e.contains("missing light"), "{e}");
    let e = error_of(r#"{"pointlights": [], "objects": []}"#);
    assert_eq!(e, "test.json: camera: missing required field");
    let e = object_error(r#"{"kind": "box", "position": [0, 0, 0], "params": {"extents": {"x": 1, "y": 1}}}"#);
    assert_eq!(e, "test.json: objects[1].params.extents.z: missing required field");
}

#[test]
fn unknown_fields_are_rejected() {
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "params": {"radius": 1, "radus": 2}}"#);
    assert!(e.starts_with("test.json: objects[1].params.radus: unknown field (expected one of: radius)"), "{e}");
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "colour": [1, 0, 0], "params": {"radius": 1}}"#);
    assert!(e.starts_with("test.json: objects[1].colour: unknown field"), "{e}");
    let e = error_of(&scene_with(OBJECT).replacen('{', r#"{"rendr": {},"#, 1));
    assert!(e.starts_with("test.json: rendr: unknown field"), "{e}");
}

#[test]
fn non_finite_and_wrong_types() {
    let e = object_error(r#"{"kind": "sphere", "position": [0, "a", 0], "params": {"radius": 1}}"#);
    assert_eq!(e, "test.json: objects[1].position[1]: must be a number, got a string");
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0], "params": {"radius": 1}}"#);
    assert_eq!(e, "test.json: objects[1].position: must have 3 components, got 2");
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "params": {"radius": null}}"#);
    assert_eq!(e, "test.json: objects[1].params.radius: must be a number, got null");
    let e = error_of(&scene_with(OBJECT).replace(r#""objects": ["#, r#""objects": {"a": ["#).replace("]}", "]}}"));
    assert_eq!(e, "test.json: objects: must be an array, got an object");
}

#[test]
fn negative_and_degenerate_sizes() {
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "params": {"radius": -1}}"#);
    assert_eq!(e, "test.json: objects[1].params.radius: must be > 0, got -1");
    let e = object_error(r#"{"kind": "box", "position": [0, 0, 0], "params": {"extents": [1, -2, 1]}}"#);
    assert_eq!(e, "test.json: objects[1].params.extents: each component must be > 0, got [1, -2, 1]");
    let e =
        object_error(r#"{"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 0, 0], "displacement": 1}}"#);
    assert_eq!(e, "test.json: objects[1].params.normal: must not be the zero vector");
    let e = object_error(r#"{"kind": "torus", "position": [0, 0, 0], "params": {"r1": 1, "r2": 0}}"#);
    assert_eq!(e, "test.json: objects[1].params.r2: must be > 0, got 0");
    let e = object_error(r#"{"kind": "cone", "position": [0, 0, 0], "params": [1, 0.5]}"#);
    assert!(e.starts_with("test.json: objects[1].params: must be [r_bottom, r_top, half_height]"), "{e}");
    let e = object_error(r#"{"kind": "cone", "position": [0, 0, 0], "params": [1, -0.5, 1]}"#);
    assert_eq!(e, "test.json: objects[1].params[1]: must be >= 0, got -0.5");
    let e = object_error(
        r#"{"kind": "boxframe", "position": [0, 0, 0], "params": {"extents": [1, 1, 1], "thickness": 3}}"#,
    );
    assert!(e.starts_with("test.json: objects[1].params.thickness: must be less than min(extents) = 1"), "{e}");
    let e = object_error(r#"{"kind": "octahedron", "position": [0, 0, 0], "params": {"s": 0}}"#);
    assert_eq!(e, "test.json: objects[1].params.s: must be > 0, got 0");
    let e = object_error(r#"{"kind": "mandelbulb", "position": [0, 0, 0], "params": {"iterations": 2.5}}"#);
    assert_eq!(e, "test.json: objects[1].params.iterations: must be a whole number, got 2.5");
}

#[test]
fn materials_out_of_range() {
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "reflection": 1.5, "params": {"radius": 1}}"#);
    assert_eq!(e, "test.json: objects[1].reflection: must be in 0..=1, got 1.5");
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "color": [2, 0, 0], "params": {"radius": 1}}"#);
    assert!(e.starts_with("test.json: objects[1].color: each component must be in 0..=1"), "{e}");
    let e = object_error(r#"{"kind": "sphere", "position": [0, 0, 0], "shininess": -1, "params": {"radius": 1}}"#);
    assert_eq!(e, "test.json: objects[1].shininess: must be >= 0, got -1");
}

#[test]
fn bad_render_settings() {
    let with = |render: &str| error_of(&scene_with(OBJECT).replacen('{', &format!(r#"{{"render": {render},"#), 1));
    assert_eq!(with(r#"{"width": 0}"#), "test.json: render.width: must be in 1..=32768, got 0");
    assert_eq!(with(r#"{"height": 40000}"#), "test.json: render.height: must be in 1..=32768, got 40000");
    // Within the per-side limits: the scene loads (a PNG of it holds a few
    // rows), and a render into a whole film refuses it before allocating.
    let big = scene_with(OBJECT).replacen('{', r#"{"render": {"width": 32768, "height": 32768},"#, 1);
    let scene = sphere::Scene::from_json(&big, "test.json").expect("a big image is not bad input");
    if sphere::settings::check_film(32768, 32768).is_err() {
        // (On a machine with more than 40 GiB free this would render.)
        let e = sphere::render(&scene, &scene.settings, &sphere::RenderOptions::default(), &|_| {}).err().unwrap();
        assert!(e.to_string().starts_with("32768x32768 needs 40.0 GiB for the whole film"), "{e}");
    }
    assert_eq!(with(r#"{"spp": 0}"#), "test.json: render.spp: must be in 1..=64, got 0");
    assert!(with(r#"{"shadows": "fuzzy"}"#).starts_with("test.json: render.shadows: unknown shadows \"fuzzy\""));
    assert!(with(r#"{"soft_k": 4}"#).starts_with("test.json: render.soft_k: only applies"));
    assert_eq!(with(r#"{"epsilon": -1}"#), "test.json: render.epsilon: must be > 0, got -1");
    assert!(with(r#"{"falloff": "cubic"}"#).starts_with("test.json: render.falloff: unknown falloff"));
    assert!(with(r#"{"rotation_convention": "zyx"}"#).starts_with("test.json: render.rotation_convention: unknown"));
}

#[test]
fn camera_checks() {
    let e = error_of(&scene_with(OBJECT).replace(r#""fov": 30"#, r#""fov": 180"#));
    assert!(e.starts_with("test.json: camera.fov: must be between 0 and 180"), "{e}");
    let e = error_of(&scene_with(OBJECT).replace(r#""fov": 30"#, r#""fov": -5"#));
    assert!(e.starts_with("test.json: camera.fov:"), "{e}");
}

/// `settings_over`: a `render` block applied over other settings (what the
/// Python API's keyword arguments go through), with the checks and the
/// messages of a scene file.
#[test]
fn settings_over_applies_a_render_block_to_other_settings() {
    use serde_json::json;
    use sphere::scene::settings_over;
    use sphere::settings::Settings;
    let soft = Settings { shadows: Shadows::Soft { k: 4.0 }, width: 320, ..Settings::default() };
    // Keys not given keep the base's values; given ones replace them.
    let s = settings_over(&soft, &json!({"height": 90, "epsilon": 1e-5}), "render()").unwrap();
    assert_eq!((s.width, s.height, s.epsilon, s.shadows), (320, 90, 1e-5, Shadows::Soft { k: 4.0 }));
    // soft_k alone changes the base's soft shadows; "soft" over soft keeps k.
    assert_eq!(settings_over(&soft, &json!({"soft_k": 9}), "r").unwrap().shadows, Shadows::Soft { k: 9.0 });
    assert_eq!(settings_over(&soft, &json!({"shadows": "soft"}), "r").unwrap().shadows, Shadows::Soft { k: 4.0 });
    let hard = Settings::default();
    let e = settings_over(&hard, &json!({"soft_k": 9}), "render()").unwrap_err().to_string();
    assert_eq!(e, "render(): soft_k: only applies with \"shadows\": \"soft\"");
    let e = settings_over(&hard, &json!({"epsilon": -1}), "render()").unwrap_err().to_string();
    assert!(e.starts_with("render(): epsilon: must be > 0"), "{e}");
    let e = settings_over(&hard, &json!({"spp": 0}), "render()").unwrap_err().to_string();
    assert!(e.starts_with("render(): spp: "), "{e}");
    let e = settings_over(&hard, &json!({"epsilom": 1}), "render()").unwrap_err().to_string();
    assert!(e.starts_with("render(): epsilom: unknown field"), "{e}");
    let e = settings_over(&hard, &json!([1]), "render()").unwrap_err().to_string();
    assert!(e.contains("must be an object"), "{e}");
    // What to_json writes of the render-block keys reads back to the same settings.
    let round = settings_over(&hard, &json!({"shadows": "soft", "soft_k": 3, "falloff": "none"}), "r").unwrap();
    let mut block = round.to_json();
    for k in ["stepping", "accumulate", "epsilon_floor", "min_step", "relaxation"] {
        block.as_object_mut().unwrap().remove(k);
    }
    assert_eq!(settings_over(&hard, &block, "r").unwrap(), round);
}
