//! Stalls: march steps that do not move their ray (`t + d` rounds back to
//! `t`), the single-precision failure the SPHERE authors met. Counted by
//! every engine, never met by the scenes in `scenes/`, met on purpose far
//! from the origin with a tiny epsilon in f32.

use sphere::engine::{self, Precision};
use sphere::{RenderOptions, Scene, Settings, render};
use std::path::PathBuf;

fn counters(scene: &Scene, settings: &Settings, engine: &str, precision: Precision) -> sphere::stats::Counters {
    let options = RenderOptions { engine: engine.into(), precision, ..RenderOptions::default() };
    render(scene, settings, &options, &|_| {}).unwrap().stats.counters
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
/// 1/16, so a step shorter than half of it (but not below epsilon) leaves t
/// where it is, and the ray stalls until the step limit. f64's spacing is
/// about 1e-10: no stall.
#[test]
fn far_from_the_origin_f32_stalls_and_every_engine_counts_it() {
    let scene = Scene::from_json(
        r#"{"camera": {"fov": 40, "position": [0, 0, 0]},
            "pointlight": {"position": [0, 0, 0], "emission": [1, 1, 1]},
            "objects": [{"kind": "sphere", "position": [0, 0, 1000000], "params": {"radius": 200000}}],
            "render": {"width": 24, "height": 12}}"#,
        "far",
    )
    .unwrap();
    let settings = Settings { epsilon: 1e-6, max_distance: 2e6, max_steps: 200, ..scene.settings.clone() };
    for e in engine::engines() {
        // The stalls layer of the image holds every pixel's share.
        let options = RenderOptions { engine: e.name().into(), precision: Precision::F32, ..RenderOptions::default() };
        let r = render(&scene, &settings, &options, &|_| {}).unwrap();
        let per_pixel: f64 = r.image.pixels.iter().map(|p| p.stalls as f64).sum();
        assert_eq!(per_pixel, r.stats.counters.stalls as f64, "{}: the stalls layer", e.name());
        assert!(r.image.pixels.iter().all(|p| p.stalls <= p.steps));
        let f32 = counters(&scene, &settings, e.name(), Precision::F32);
        let f64 = counters(&scene, &settings, e.name(), Precision::F64);
        println!(
            "{}: f32 {} stalls, {} rays at the step limit; f64 {} stalls",
            e.name(),
            f32.stalls,
            f32.rays_at_step_limit,
            f64.stalls
        );
        assert!(f32.stalls > 0, "{}: no f32 stall counted", e.name());
        assert!(f32.rays_at_step_limit > 0, "{}: stalled rays end at the step limit", e.name());
        assert!(f32.stalls <= f32.steps);
        assert_eq!(f64.stalls, 0, "{}: f64 stalled", e.name());
    }
}
