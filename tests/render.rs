//! Renders checked against answers worked out independently: analytic
//! ray–sphere intersections, hand-computed shading, reflection depth and
//! shadows. Each check runs on every engine, culling mode and precision.

use sphere::engine::{self, Culling, Precision};
use sphere::{Image, RenderOptions, Scene, render};

fn load(json: &str) -> Scene {
    Scene::from_json(json, "test.json").unwrap()
}

fn render_scene(scene: &Scene) -> Image {
    render(scene, &scene.settings, &RenderOptions::default(), &|_| {}).unwrap().image
}

/// The scene rendered by every engine (the `simd` engine in each culling
/// mode) in both precisions, each with its name.
fn renders(scene: &Scene) -> Vec<(String, Image)> {
    let mut out = Vec::new();
    for e in engine::engines() {
        let cullings =
            if e.culls() { vec![Culling::Off, Culling::Exact, Culling::Bounded] } else { vec![Culling::Off] };
        for culling in cullings {
            for precision in [Precision::F64, Precision::F32] {
                let options = RenderOptions { engine: e.name().into(), precision, culling, ..RenderOptions::default() };
                let image = render(scene, &scene.settings, &options, &|_| {}).unwrap().image;
                out.push((format!("{} {} culling {}", e.name(), precision.name(), culling.name()), image));
            }
        }
    }
    out
}

/// One unit sphere at z = 5 in front of a camera at the origin; `render` and
/// `material` are spliced in.
fn single_sphere(material: &str, light: &str, render: &str) -> String {
    format!(
        r#"{{"camera": {{"fov": 30, "position": [0, 0, 0]}},
           "pointlights": [{light}],
           "objects": [{{"kind": "sphere", "position": [0, 0, 5], {material} "params": {{"radius": 1}}}}],
           "render": {render}}}"#
    )
}

#[test]
fn silhouette_and_depth_match_analytic_intersection() {
    let scene = load(&single_sphere("", "", r#"{"width": 41, "height": 41}"#));
    for (what, image) in renders(&scene) {
        silhouette_and_depth(&what, &image);
    }
}

fn silhouette_and_depth(what: &str, image: &Image) {
    let tan_half = (15f64).to_radians().tan();
    let mut checked = 0;
    for y in 0..41 {
        for x in 0..41 {
            let d = glam::DVec3::new(
                (2.0 * (x as f64 + 0.5) / 41.0 - 1.0) * tan_half,
                (1.0 - 2.0 * (y as f64 + 0.5) / 41.0) * tan_half,
                1.0,
            )
            .normalize();
            // Distance of the ray from the sphere centre, and the entry point.
            let c = glam::DVec3::new(0.0, 0.0, 5.0);
            let along = d.dot(c);
            let miss_distance = (c - d * along).length();
            let p = image.pixel(x, y);
            if miss_distance < 0.99 {
                assert_eq!(p.object_id, 0.0, "{what}: pixel {x},{y} should hit");
                let t = along - (1.0 - miss_distance * miss_distance).sqrt();
                assert!((p.depth as f64 - t).abs() < 2e-3, "{what}: depth {} vs {t} at {x},{y}", p.depth);
                checked += 1;
            } else if miss_distance > 1.01 {
                assert_eq!(p.object_id, -1.0, "{what}: pixel {x},{y} should miss");
                assert_eq!(p.depth, f32::INFINITY);
            }
        }
    }
    assert!(checked > 100, "{what}: only {checked} pixels hit");
    let centre = image.pixel(20, 20);
    assert!((centre.depth - 4.0).abs() < 1e-3, "{what}");
    let n = centre.normal;
    assert!((n[0].abs() + n[1].abs() + (n[2] + 1.0).abs()) < 1e-3, "{what}: {n:?}");
}

#[test]
fn diffuse_shading_by_hand() {
    // Light at the camera, no falloff, no ambient, no specular: the centre
    // pixel sees n·l = 1, so its radiance is albedo ⊙ emission.
    let scene = load(&single_sphere(
        r#""color": [0.5, 0.25, 0.125],"#,
        r#"{"position": [0, 0, 0], "emission": [1, 2, 4]}"#,
        r#"{"width": 9, "height": 9, "falloff": "none", "ambient": 0, "specular": 0}"#,
    ));
    for (what, image) in renders(&scene) {
        let rgb = image.pixel(4, 4).rgb;
        for (got, want) in rgb.iter().zip([0.5, 0.5, 0.5]) {
            // The pixel centre ray is 1/81 of the field off axis: n·l = 1 − O(1e-5).
            assert!((got - want).abs() < 1e-3, "{what}: {rgb:?}");
        }
    }
    // Linear falloff divides by the distance to the light (4 at the centre).
    let scene = load(&single_sphere(
        r#""color": [0.5, 0.25, 0.125],"#,
        r#"{"position": [0, 0, 0], "emission": [1, 2, 4]}"#,
        r#"{"width": 9, "height": 9, "falloff": "linear", "ambient": 0.1, "specular": 0}"#,
    ));
    for (what, image) in renders(&scene) {
        let rgb = image.pixel(4, 4).rgb;
        for (got, want) in rgb.iter().zip([0.05 + 0.125, 0.025 + 0.125, 0.0125 + 0.125]) {
            assert!((got - want).abs() < 1e-3, "{what}: {rgb:?}");
        }
    }
}

#[test]
fn shadows_block_the_light() {
    // A floor lit from straight above; a sphere between light and floor casts
    // its shadow around x = 1.5·20/10 = 3 (radius ≈ 2) on the floor. The camera at height 4
    // looks straight down (course convention: world = Rx(−α)·…, and
    // Rx(90°)·(0, 0, 1) = (0, −1, 0), so α = −90 turns +z to −y), seeing
    // x in ±4·tan 30° ≈ ±2.3.
    let json = |shadows: &str| {
        format!(
            r#"{{"camera": {{"fov": 60, "position": [0, 4, 0], "rotation": [-90, 0, 0]}},
               "pointlight": {{"position": [0, 20, 0], "emission": [1, 1, 1]}},
               "objects": [
                 {{"kind": "plane", "position": [0, 0, 0], "color": [1, 1, 1], "params": {{"normal": [0, 1, 0], "displacement": 0}}}},
                 {{"kind": "sphere", "position": [1.5, 10, 0], "color": [1, 1, 1], "params": {{"radius": 1}}}}
               ],
               "render": {{"width": 21, "height": 21, "falloff": "none", "ambient": 0.25, "specular": 0, "shadows": "{shadows}"}}}}"#
        )
    };
    let none = render_scene(&load(&json("none")));
    // Shadowed floor gets the ambient term alone.
    let in_shadow =
        |img: &Image| img.pixels.iter().filter(|p| p.object_id == 0.0 && (p.rgb[0] - 0.25).abs() < 1e-6).count();
    assert_eq!(in_shadow(&none), 0);
    for (what, hard) in renders(&load(&json("hard"))) {
        let centre = hard.pixel(10, 10);
        assert_eq!(centre.object_id, 0.0, "{what}: the camera should look down at the floor");
        assert!((centre.depth - 4.0).abs() < 1e-3, "{what}");
        // Lit floor: ambient + n·l, with n·l ≈ 1 under a light 20 units up.
        assert!((centre.rgb[0] - 1.25).abs() < 1e-2, "{what}: {:?}", centre.rgb);
        let shadowed = in_shadow(&hard);
        assert!(shadowed > 10, "{what}: only {shadowed} floor pixels in shadow");
        // The umbra is right of centre (x > 0 is the right of the image here).
        let right_half =
            hard.pixels.iter().enumerate().filter(|(i, p)| i % 21 > 10 && (p.rgb[0] - 0.25).abs() < 1e-6).count();
        assert_eq!(right_half, shadowed, "{what}: shadow on the wrong side");
    }
}

#[test]
fn reflection_depth_is_exact() {
    // A perfect mirror against a coloured background: one bounce shows the
    // background, zero bounces leave the mirror black.
    let scene = |depth: u32| {
        load(&single_sphere(
            r#""reflection": 1, "color": [1, 1, 1],"#,
            r#"{"position": [0, 5, 0], "emission": [1, 1, 1]}"#,
            &format!(r#"{{"width": 9, "height": 9, "max_depth": {depth}, "background": [0.2, 0.3, 0.4]}}"#),
        ))
    };
    for (what, image) in renders(&scene(0)) {
        assert_eq!(image.pixel(4, 4).rgb, [0.0, 0.0, 0.0], "{what}");
    }
    for (what, image) in renders(&scene(1)) {
        let one = image.pixel(4, 4).rgb;
        for (got, want) in one.iter().zip([0.2, 0.3, 0.4]) {
            assert!((got - want).abs() < 1e-6, "{what}: {one:?}");
        }
    }
}

#[test]
fn threads_and_precisions_agree() {
    let scene = load(&single_sphere(
        r#""color": [0.9, 0.4, 0.1], "shininess": 20,"#,
        r#"{"position": [2, 5, 0], "emission": [20, 20, 20]}"#,
        r#"{"width": 48, "height": 24, "spp": 2}"#,
    ));
    let with = |threads: usize, precision: sphere::Precision| {
        let options = RenderOptions { threads: Some(threads), precision, ..RenderOptions::default() };
        render(&scene, &scene.settings, &options, &|_| {}).unwrap().image
    };
    let one = with(1, sphere::Precision::F64);
    assert_eq!(one, with(2, sphere::Precision::F64), "thread count changed the image");
    let f32 = with(2, sphere::Precision::F32);
    let worst = sphere::output::srgb8(&one, 1.0)
        .iter()
        .zip(sphere::output::srgb8(&f32, 1.0))
        .map(|(a, b)| (*a as i32 - b as i32).abs())
        .max()
        .unwrap();
    assert!(worst <= 2, "f32 differs from f64 by {worst}/255");
}

#[test]
fn rotation_conventions_differ_on_rotated_objects() {
    let json = |conv: &str| {
        format!(
            r#"{{"camera": {{"fov": 40, "position": [0, 0, 0]}},
               "pointlight": {{"position": [0, 10, 0], "emission": [10, 10, 10]}},
               "objects": [{{"kind": "box", "position": [0, 0, 6], "rotation": [30, 30, 30],
                             "params": {{"extents": [2, 0.3, 0.3]}}}}],
               "render": {{"width": 40, "height": 40, "rotation_convention": "{conv}"}}}}"#
        )
    };
    let course = render_scene(&load(&json("course")));
    let sphere = render_scene(&load(&json("sphere")));
    let differ = course.pixels.iter().zip(&sphere.pixels).filter(|(a, b)| a.object_id != b.object_id).count();
    assert!(differ > 20, "conventions gave nearly the same silhouette ({differ} pixels differ)");
}

/// A light as far away as the precision allows, and as bright, lights the
/// scene as a near one in the same direction does (linear falloff:
/// emission / distance is 1 in both); one a little beyond is refused with
/// the JSON path, not rendered dark (its squared distance would be
/// infinite: the image was silently unlit before the check).
#[test]
fn lights_at_the_magnitude_limit_light_the_scene_and_beyond_it_are_refused() {
    let scene_with = |far: f64| {
        let light = format!(r#"{{"position": [0, {far:e}, 0], "emission": [{far:e}, {far:e}, {far:e}]}}"#);
        load(&single_sphere("", &light, r#"{"width": 24, "height": 24, "falloff": "linear"}"#))
    };
    let near = scene_with(1e4);
    for precision in [Precision::F64, Precision::F32] {
        let limit = precision.magnitude_limit();
        let options = RenderOptions { precision, ..RenderOptions::default() };
        let image = |scene: &Scene| render(scene, &scene.settings, &options, &|_| {}).unwrap().image;
        let (reference, far) = (image(&near), image(&scene_with(0.9 * limit)));
        let lit = reference.pixels.iter().filter(|p| p.rgb[0] > 0.2).count();
        assert!(lit > 50, "{}: the near light lights only {lit} pixels", precision.name());
        let (a, b) = (sphere::output::srgb8(&reference, 1.0), sphere::output::srgb8(&far, 1.0));
        let worst = a.iter().zip(&b).map(|(x, y)| (*x as i32 - *y as i32).abs()).max();
        assert!(worst <= Some(2), "{}: 8-bit values up to {worst:?}/255 apart", precision.name());

        let beyond = scene_with(1.1 * limit);
        match render(&beyond, &beyond.settings, &options, &|_| {}) {
            Err(e) => assert!(e.to_string().contains("pointlights[0].position: a magnitude of"), "{e}"),
            Ok(_) => panic!("{}: a light at 1.1 x {limit:e} rendered", precision.name()),
        }
    }
}
