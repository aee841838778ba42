//! Stalls: march steps that do not move their ray (`t + d` rounds back to
//! `t`), the single-precision failure the SPHERE authors met. Counted by
//! every engine, never met by the scenes in `scenes/`, met on purpose far
//! from the origin with a tiny epsilon in f32.

use sphere::engine::{self, Culling, Precision};
use sphere::{RenderOptions, Scene, Settings, render};
use std::path::PathBuf;

fn counters(scene: &Scene, settings: &Settings, engine: &str, precision: Precision) -> sphere::stats::Counters {
    counters_with(scene, settings, &RenderOptions { engine: engine.into(), precision, ..RenderOptions::default() })
}

fn counters_with(scene: &Scene, settings: &Settings, options: &RenderOptions) -> sphere::stats::Counters {
    render(scene, settings, options, &|_| {}).unwrap().stats.counters
}

#[test]
fn no_scene_stalls_in_either_precision() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    for path in files {
        let scene = Scene::load(&path).unwrap();
        let settings = Settings { width: 64, height: 36, spp: 1, ..scene.settings.clone() };
        for e in engine::engines() {
            for precision in [Precision::F64, Precision::F32] {
                let c = counters(&scene, &settings, e.name(), precision);
                println!(
                    "{} {} {}: {} steps, {} stalled",
                    path.display(),
                    e.name(),
                    precision.name(),
                    c.steps,
                    c.stalls
                );
                assert_eq!(c.stalls, 0, "{} {} {}", path.display(), e.name(), precision.name());
            }
        }
    }
}

/// A sphere a million units away, hit epsilon 1e-6: f32's spacing there is
/// 1/16, so with an absolute epsilon (`epsilon_floor: false`) a step shorter
/// than half of it (but not below epsilon) leaves t where it is, and the ray
/// stalls until the step limit. f64's spacing is about 1e-10: no stall. With
/// the floor (the default) the epsilon at t is at least that spacing, and
/// nothing stalls in either precision.
#[test]
fn far_from_the_origin_f32_stalls_without_the_epsilon_floor() {
    let scene = Scene::from_json(
        r#"{"camera": {"fov": 40, "position": [0, 0, 0]},
            "pointlight": {"position": [0, 0, 0], "emission": [1, 1, 1]},
            "objects": [{"kind": "sphere", "position": [0, 0, 1000000], "params": {"radius": 200000}}],
            "render": {"width": 24, "height": 12}}"#,
        "far",
    )
    .unwrap();
    let floored = Settings { epsilon: 1e-6, max_distance: 2e6, max_steps: 200, ..scene.settings.clone() };
    assert!(floored.stepping.epsilon_floor, "the floor is the default");
    let absolute = Settings { stepping: sphere::stepping::Stepping::PLAIN, ..floored.clone() };
    for e in engine::engines() {
        // The stalls layer of the image holds every pixel's share.
        let options = RenderOptions { engine: e.name().into(), precision: Precision::F32, ..RenderOptions::default() };
        let r = render(&scene, &absolute, &options, &|_| {}).unwrap();
        let per_pixel: f64 = r.image.pixels.iter().map(|p| p.stalls as f64).sum();
        assert_eq!(per_pixel, r.stats.counters.stalls as f64, "{}: the stalls layer", e.name());
        assert!(r.image.pixels.iter().all(|p| p.stalls <= p.steps));
        let f32 = r.stats.counters;
        let f64 = counters(&scene, &absolute, e.name(), Precision::F64);
        let fixed = counters(&scene, &floored, e.name(), Precision::F32);
        println!(
            "{}: absolute epsilon: f32 {} stalls, {} rays at the step limit; f64 {} stalls; with the floor: f32 {} stalls, {} at the limit",
            e.name(),
            f32.stalls,
            f32.rays_at_step_limit,
            f64.stalls,
            fixed.stalls,
            fixed.rays_at_step_limit
        );
        assert!(f32.stalls > 0, "{}: no f32 stall counted", e.name());
        assert!(f32.rays_at_step_limit > 0, "{}: stalled rays end at the step limit", e.name());
        assert!(f32.stalls <= f32.steps);
        assert_eq!(f64.stalls, 0, "{}: f64 stalled", e.name());
        assert_eq!(fixed.stalls, 0, "{}: f32 stalled with the epsilon floor", e.name());
        assert_eq!(fixed.rays_at_step_limit, 0, "{}: f32 at the step limit with the epsilon floor", e.name());
    }
}

/// The SPHERE authors' failure on a scene of ours: the showcase in f32 with
/// the hit epsilon lowered to 1e-7, below the spacing of floats at the
/// scene's distances. With an absolute epsilon most camera rays stall (at
/// 320x180: 38,142 of 57,600 pixels at the step limit); with the floor none.
/// Exact culling marches as the SPHERE tracer did (every step the scene's
/// distance). Bounded steps, the default, go to a plane in one step along
/// the ray, so the rays that crept toward the ground in ever smaller steps
/// no longer stall there: fewer pixels reach the limit.
#[test]
fn the_showcase_stalls_at_a_tiny_absolute_epsilon_in_f32_only() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.json");
    let scene = Scene::load(&path).unwrap();
    let floored = Settings { width: 64, height: 36, spp: 1, epsilon: 1e-7, ..scene.settings.clone() };
    let absolute = Settings { stepping: sphere::stepping::Stepping::PLAIN, ..floored.clone() };
    let exact = |settings: &Settings, precision| {
        let options =
            RenderOptions { engine: "simd".into(), precision, culling: Culling::Exact, ..RenderOptions::default() };
        counters_with(&scene, settings, &options)
    };
    let f32 = exact(&absolute, Precision::F32);
    let f64 = exact(&absolute, Precision::F64);
    let fixed = exact(&floored, Precision::F32);
    let bounded = counters(&scene, &absolute, "simd", Precision::F32);
    let bounded_fixed = counters(&scene, &floored, "simd", Precision::F32);
    println!(
        "absolute: f32 {} stalls, {} pixels at the limit; f64 {}; floor: f32 {}; bounded steps: f32 {} stalls, {} pixels at the limit, with the floor {}",
        f32.stalls,
        f32.pixels_at_step_limit,
        f64.stalls,
        fixed.stalls,
        bounded.stalls,
        bounded.pixels_at_step_limit,
        bounded_fixed.stalls
    );
    assert!(f32.pixels_at_step_limit > 64 * 36 / 4, "{} pixels at the step limit", f32.pixels_at_step_limit);
    assert!(f32.stalls > 0);
    assert_eq!(f64.stalls, 0);
    assert_eq!(fixed.stalls, 0);
    assert!(bounded.stalls > 0, "bounded steps stall on the curved objects");
    assert!(
        bounded.pixels_at_step_limit < f32.pixels_at_step_limit,
        "bounded steps: {} pixels at the step limit, exact {}",
        bounded.pixels_at_step_limit,
        f32.pixels_at_step_limit
    );
    assert_eq!(bounded_fixed.stalls, 0);
}
