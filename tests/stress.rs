//! The stress suite: scenes built to break a sphere tracer, one JSON file
//! each in `tests/stress/` (the file name says what it stresses), rendered
//! by every engine in f64 and f32 with the scene's own settings (defaults
//! but for a tiny size and, where the scene needs it, a longer
//! `max_distance`, an epsilon or `"falloff": "none"` so far objects are lit).
//!
//! | file (`tests/stress/*.json`) | why |
//! |---|---|
//! | `far_sphere_and_box_at_1e4` | f32 spacing at t = 1e4 is 1e-3, ten times the hit epsilon: the epsilon floor must act |
//! | `far_sphere_and_box_at_1e6` | spacing 1/16 at t = 1e6: the stall scene of `tests/stalls.rs`, at the default epsilon, with faces |
//! | `tiny_sphere_radius_1e-4_at_default_epsilon` | an object as small as the hit epsilon, seen from 1e-3: the hit shell is twice the sphere, the ray offset (10 epsilon) ten times its size |
//! | `tiny_sphere_radius_1e-4_epsilon_1e-7` | the same sphere resolved with epsilon 1e-7: normals' central differences at 1e-7 |
//! | `grazing_plane_camera_1e-3_above` | camera rays that run almost parallel to a plane take ~ln(h/eps)/slope steps |
//! | `grazing_box_top_face_camera_1e-3_above` | the same along the top face of a long box, with its edges |
//! | `camera_at_the_centre_of_a_sphere` | every camera ray starts inside: hit at t = 0, and the SDF's gradient is zero at the centre (no normal) |
//! | `camera_inside_a_box` | camera inside a rotated box, off centre: hit at t = 0 with a normal |
//! | `coincident_identical_boxes` | two identical boxes: exact distance ties, which the object order must break the same way everywhere |
//! | `touching_spheres` | two reflective spheres touching at one point in the image centre: rays into the crevice, reflections between them |
//! | `ray_parallel_to_a_long_box_face_at_1.5_epsilon` | the centre row's rays run parallel to a face 1.5 epsilon away: steps of 1.5 epsilon until the step limit |
//! | `thin_torus_r2_over_r1_1e-3_seen_close` | a torus tube 1/1000 of its ring, sub-pixel even from 0.3 away: rays pass close by |
//! | `thin_torus_r2_over_r1_1e-3_seen_whole` | the same kind of ring seen whole, tilted, from 6 units |
//! | `huge_cone_camera_20_from_its_side` | a cone of size 1e6 seen from 20 units: SDF terms of 5e5 cancel to distances of 20 (f32's spacing there is 1/32) |
//! | `huge_cone_seen_whole_from_3e6` | the same cone seen whole from 3e6 units |
//! | `rotations_of_1e-7_degrees` | rotations that are nearly but not exactly the identity (objects and camera) |
//! | `rotations_of_1e7_degrees` | angles of 1e7 degrees (objects and camera): sin and cos of large arguments |
//! | `mandelbulb_1000_iterations` | the Mandelbulb at the most iterations the format allows |
//! | `regression_algorithmic_cache_trusts_the_mandelbulb_estimator` | found by `tests/properties.rs`: the `algorithmic` engine's image differs from the baseline's (f64) with a Mandelbulb and another object |
//! | `regression_f32_normals_inside_a_plane` | found by `tests/properties.rs`: camera inside a plane's half-space, f32 normals where the SDF is far from 0 |
//! | `regression_f32_edge_on_light_and_a_shadow_ray_at_the_step_limit` | the worst f32 case of the property tests: a light edge-on to a face |
//! | `bowl_of_40_planes_and_8_walls_seen_in_a_mirror` | 48 planes, more than packets test one by one: candidates come through the plane tree (`src/planes.rs`); a bowl of 40 nearly level facets, 8 nearly parallel walls behind the camera seen only in a mirror sphere |
//! | `ray_in_the_f32_hit_shell_of_a_sphere_at_1e5` | one pixel whose ray passes 0.006 from a sphere 1e5 away: inside f32's floored hit shell (0.012 there), outside f64's; the culling slack must cover the shell |
//! | (generated, [`ten_thousand_generated_objects`]) | 10,000 objects from `sphere generate --objects 10000 --seed 1`, 32x18 |
//!
//! What every render must do (`check`): finish; no rgb or normal value NaN
//! or infinite; depth finite on a hit and +inf exactly on a miss; object id
//! −1 or an object's index; normals unit length (or zero where the SDF has
//! no gradient); every pixel's `steps` (all rays of the pixel, see
//! `Pixel::steps`) within `max_steps` times the rays a pixel can trace, and
//! its stalls within its steps; the pixels' steps and stalls add up to the
//! render's counters. f64 never stalls, and neither does f32 in its default
//! mode (the epsilon floor, `docs/precision.md`). Pixels at the step limit
//! are recorded (printed), not bounded: some scenes here are built to reach it.
//!
//! f32 against f64, per engine, on pixels whose centre ray hit the same
//! object in both: the share of 8-bit channel values within 1/255 is
//! printed and must be at least the scene's bound in the table of
//! `stress!` below. The bounds are the worst share measured over the
//! three engines (see the table's comments) less a margin of 0.02, rounded
//! down to 0.01.
//!
//! Also, per scene: every engine's f64 image against the baseline's, with
//! the tolerance of `tests/agreement.rs` (99.9% of values within 1/255; the
//! simd engine with exact culling, which takes the baseline's steps, and
//! with its default bounded culling at the measured `BOUNDED_WITHIN_1`);
//! the simd engine's bounded culling in f32 against the baseline's f32
//! image at the same bound; and the simd engine without culling against
//! exact culling, bit for bit, in both precisions. Every render above but
//! these uses the defaults.
//!
//! Run `cargo test --release --test stress -- --nocapture` for the figures.

mod common;

use common::{F64_WITHIN_1, agreement, check, within};
use sphere::engine::{self, Culling, Engine, Precision};
use sphere::scene::generate::Spec;
use sphere::{RenderOptions, Scene, render};
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/stress")
}

/// Renders `scene` with every engine of `engines` in both precisions, checks
/// every render, prints the figures and asserts the properties.
fn stress(name: &str, scene: &Scene, engines: &[&dyn Engine], f32_within_1: f64) {
    let s = &scene.settings;
    let mut failures = Vec::new();
    let mut f64_images = Vec::new();
    let mut f32_images = Vec::new();
    for e in engines {
        let mut images = Vec::new();
        for precision in [Precision::F64, Precision::F32] {
            let label = format!("{name} {} {}", e.name(), precision.name());
            let options = RenderOptions { engine: e.name().into(), precision, ..RenderOptions::default() };
            let r = render(scene, s, &options, &|_| {}).unwrap();
            let c = r.stats.counters;
            println!(
                "{label}: {:.2} s, {} steps, {} stalls, {} pixels and {} rays at the step limit",
                r.stats.wall_time.as_secs_f64(),
                c.steps,
                c.stalls,
                c.pixels_at_step_limit,
                c.rays_at_step_limit
            );
            failures.extend(check(scene, s, &r.image, &c).into_iter().map(|m| format!("{label}: {m}")));
            if c.stalls > 0 {
                failures.push(format!("{label}: {} stalled steps", c.stalls));
            }
            images.push(r.image);
        }
        let a = agreement(&images[1], &images[0], s.exposure, 1);
        let share = a.share();
        println!(
            "{name} {}: f32 vs f64 within 1/255 on {} same-object pixels: {share:.4} ({} of {} values off)",
            e.name(),
            a.pixels,
            a.off,
            a.channels
        );
        if share < f32_within_1 {
            failures.push(format!("{name} {}: f32 within 1/255 of f64 {share:.4} < {f32_within_1}", e.name()));
        }
        f32_images.push((e.name(), images.pop().expect("the f32 render")));
        f64_images.push((e.name(), images.pop().expect("the f64 render")));
    }
    // The engines' f64 images against the first engine's (baseline), with
    // the tolerance of `tests/agreement.rs`; the simd engine with exact
    // culling, which marches as the baseline does. Its default, bounded
    // culling, takes other steps and is held to BOUNDED_WITHIN_1 below.
    let run_simd = |precision, culling| {
        let options = RenderOptions { engine: "simd".into(), precision, culling, ..RenderOptions::default() };
        render(scene, s, &options, &|_| {}).unwrap().image
    };
    // The simd engine with exact culling, f64 and f32, rendered once for
    // both checks below.
    let precisions = [Precision::F64, Precision::F32];
    let has_simd = engines.iter().any(|e| e.name() == "simd");
    let exact: Vec<_> =
        if has_simd { precisions.iter().map(|&p| run_simd(p, Culling::Exact)).collect() } else { vec![] };
    let (first, reference) = &f64_images[0];
    for (e, image) in &f64_images[1..] {
        let (image, label) = if *e == "simd" { (&exact[0], "simd (exact culling)") } else { (image, *e) };
        let share = within(reference, image, s.exposure, 1);
        println!("{name} {label} f64 vs {first} f64: within 1/255 {share:.4}");
        if share < F64_WITHIN_1 {
            failures.push(format!("{name} {label}: f64 within 1/255 of {first} {share:.4} < {F64_WITHIN_1}"));
        }
    }
    // Bounded culling in both precisions: against the first engine's image
    // in the same precision (in f32 that is where the culling slack must
    // cover the hit shell's floor, which grows with t).
    for (images, precision) in [(&f64_images, "f64"), (&f32_images, "f32")] {
        let Some((_, bounded)) = images.iter().find(|(e, _)| *e == "simd") else { continue };
        assert_eq!(Culling::DEFAULT, Culling::Bounded, "the simd image above is the default's");
        let (first, reference) = &images[0];
        let share = within(reference, bounded, s.exposure, 1);
        println!("{name} simd (bounded culling) {precision} vs {first} {precision}: within 1/255 {share:.4}");
        if share < BOUNDED_WITHIN_1 {
            failures.push(format!(
                "{name} simd bounded: {precision} within 1/255 of {first} {share:.4} < {BOUNDED_WITHIN_1}"
            ));
        }
    }
    // The simd engine without culling: the image of exact culling, to the bit.
    for (precision, on) in precisions.into_iter().zip(&exact) {
        let off = run_simd(precision, Culling::Off);
        let differ = on.pixels.iter().zip(&off.pixels).filter(|(p, q)| p != q).count();
        if differ > 0 {
            failures.push(format!("{name} simd {}: culling off changes {differ} pixels", precision.name()));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Least share of f64 channel values within 1/255 of the baseline for the
/// simd engine's default, bounded culling. Its steps stop at other points
/// within epsilon of a surface, which moves the normal where a feature is
/// not much larger than epsilon. Measured 2026-12-15 (87e4eeb+): every
/// stress scene at or above 0.999 but two, the thin torus seen close
/// (0.9969: 12 of 3,888 values off, by up to 0.02, where the 1e-3 tube's
/// silhouette is hit 5e-5 elsewhere) and the 10,000 generated objects
/// (0.9983); the bound is the worst less a few values.
const BOUNDED_WITHIN_1: f64 = 0.995;

fn stress_file(file: &str, f32_within_1: f64) {
    let scene = Scene::load(&dir().join(file)).unwrap();
    let s = &scene.settings;
    assert!(s.width * s.height <= 64 * 36, "{file}: keep stress scenes tiny, got {}x{}", s.width, s.height);
    stress(file.trim_end_matches(".json"), &scene, engine::engines(), f32_within_1);
}

macro_rules! stress {
    ($($test:ident: $file:literal, $bound:expr;)*) => {
        $(
            #[test]
            fn $test() {
                stress_file($file, $bound);
            }
        )*
        const FILES: &[&str] = &[$($file),*];
    };
}

// Test, file, least share of f32 channel values within 1/255 of f64 on
// same-object pixels (any engine). Measured 2026-12-15 at HEAD c110dc8+ (the
// `floor` stepping with the normals' and offsets' floor), per scene: stalled
// steps in f64 / f32 (all engines), pixels at the step limit f64 / f32 (all
// engines alike), and the worst f32 share of the three engines.
stress! {
    // 0 / 0 stalls; 0 / 0 at the limit; 0.9815 (12 of 648 values off)
    far_at_1e4: "far_sphere_and_box_at_1e4.json", 0.96;
    // 0 / 0; 0 / 0 (2 f64 shadow rays at the limit); 0.9969
    far_at_1e6: "far_sphere_and_box_at_1e6.json", 0.97;
    // 0 / 0; 0 / 0; 1.0
    tiny_sphere_default_epsilon: "tiny_sphere_radius_1e-4_at_default_epsilon.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    tiny_sphere_epsilon_1e7: "tiny_sphere_radius_1e-4_epsilon_1e-7.json", 0.98;
    // 0 / 0; 48 / 48 (the row at the horizon); 1.0
    grazing_plane: "grazing_plane_camera_1e-3_above.json", 0.98;
    // 0 / 0; 48 / 48; 1.0
    grazing_box_face: "grazing_box_top_face_camera_1e-3_above.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    camera_at_sphere_centre: "camera_at_the_centre_of_a_sphere.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    camera_inside_box: "camera_inside_a_box.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    coincident_boxes: "coincident_identical_boxes.json", 0.98;
    // 0 / 0; 0 / 0; 0.9992
    touching_spheres: "touching_spheres.json", 0.97;
    // 0 / 0; 48 / 48 (the centre row); 1.0
    parallel_to_face_at_epsilon: "ray_parallel_to_a_long_box_face_at_1.5_epsilon.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    thin_torus_close: "thin_torus_r2_over_r1_1e-3_seen_close.json", 0.98;
    // 0 / 0; 0 / 0; 1.0 (only 4 pixels hit the tube)
    thin_torus_whole: "thin_torus_r2_over_r1_1e-3_seen_whole.json", 0.98;
    // 0 / 0; 0 / 0; 0.9990
    huge_cone_side: "huge_cone_camera_20_from_its_side.json", 0.97;
    // 0 / 0; 0 / 0; 0.9093: f32 normals at |p| ~ 1e6 are off by ~0.03 (h is
    // 64 roundoffs of |p|, the SDF's rounding there ~0.1), all within 8/255
    huge_cone_whole: "huge_cone_seen_whole_from_3e6.json", 0.88;
    // 0 / 0; 0 / 0; 1.0
    rotations_1e_minus_7: "rotations_of_1e-7_degrees.json", 0.98;
    // 0 / 0; 0 / 0; 1.0
    rotations_1e7: "rotations_of_1e7_degrees.json", 0.98;
    // 0 / 0; 0 / 0; 0.9960
    mandelbulb_1000: "mandelbulb_1000_iterations.json", 0.97;
    // Failed until the algorithmic engine stopped trusting the Mandelbulb's
    // estimator as a 1-Lipschitz bound in its closest-object cache
    // (src/engine/algorithmic.rs, `non_lipschitz`): found by
    // properties::f64_engines_agree. 1 pixel of 144 differed from baseline
    // (f64 share 0.9931 < 0.999): at step 8 of pixel (3, 4) the cache returned
    // the box's 0.662 where the bulb's estimate is 0.577 (it jumps there from
    // the distance to its bounding ball), the march ended 3.5e-5 further on,
    // and the fractal's normal there turned the light away (rgb 0.004 -> 1.65).
    // 0 / 0; 0 / 0; 1.0
    regression_algorithmic_mandelbulb: "regression_algorithmic_cache_trusts_the_mandelbulb_estimator.json", 0.98;
    // Found by properties::f32_agrees_with_f64 under a first per-case bound
    // of 0.9 set before the spread was measured (the measured bound is lower,
    // see tests/properties.rs): the camera inside a plane's half-space, every
    // ray hits at t = 0 where the SDF is -4.8; the f32 normal's differences
    // lose digits to that value, shininess 81 magnifies it. 0 / 0; 0 / 0;
    // 0.8843 (50 of 432 values off, none by more than 8/255)
    regression_f32_normals_inside_a_plane: "regression_f32_normals_inside_a_plane.json", 0.86;
    // The worst f32 case without a Mandelbulb in 10,000 random ones: a light
    // edge-on to a box face; in f32 n·l > 0 where it is 0 in f64, the shadow
    // ray grazes the face 10 epsilons off it for 1,000 steps, ends at the
    // step limit and counts as unshadowed (a lit pixel, 0.80 against 0.04).
    // 0 / 0; 0 / 0 (1 f32 shadow ray at the limit); 0.75 (2 of 8 pixels)
    regression_f32_edge_on_light: "regression_f32_edge_on_light_and_a_shadow_ray_at_the_step_limit.json", 0.73;
    // 0 / 0; 0 / 0; 1.0. Exact and bounded culling match the baseline on
    // every value (1.0); with the plane tree's box bound made +inf (every
    // group skipped) they fell to 0.47 and 0.42, and culling off changed
    // 2,042 of the 2,304 pixels
    bowl_of_planes: "bowl_of_40_planes_and_8_walls_seen_in_a_mirror.json", 0.98;
    // The centre ray passes 0.006 from the sphere at t = 1e5: a miss in f64
    // (epsilon 1e-4), a hit in f32 (the floored epsilon there is 2u·t =
    // 0.012). The culling slack must cover that shell: its epsilon part
    // alone (0.0014) culls the sphere and bounded culling misses it (the
    // f32 check of bounded culling above). No same-object pixel.
    f32_hit_shell_at_1e5: "ray_in_the_f32_hit_shell_of_a_sphere_at_1e5.json", 0.98;
}

/// Every file in `tests/stress/` has its test above, and every test its file.
#[test]
fn every_stress_scene_is_tested() {
    let mut on_disk: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".json"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
}

/// 10,000 objects, generated (as `sphere generate --objects 10000 --seed 1`)
/// rather than committed, at 32x18.
#[test]
fn ten_thousand_generated_objects() {
    let mut scene = Spec::objects(10_000, &[], 1).unwrap().scene().unwrap();
    assert_eq!(scene.objects.len(), 10_000);
    scene.settings.width = 32;
    scene.settings.height = 18;
    // 0 / 0 stalls; 0 / 0 at the limit; 0.9965. 18 s of the suite's 23 (2
    // cores): baseline 7 s a render, algorithmic 3.5 s, simd 0.07 s.
    stress("generated 10000 objects", &scene, engine::engines(), 0.97);
}
