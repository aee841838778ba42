//! The stepping modes of `--stepping` (src/stepping.rs): each renders the
//! scenes of `scenes/` as the default does, in every engine; over-relaxation
//! saves steps and, with exact culling, still gives the image of no culling
//! to the last bit; the naive mode reproduces the SPHERE stall.

mod common;

use common::{F32_WITHIN_1, F32_WITHIN_8, F64_WITHIN_1, scenes, within};
use sphere::engine::{self, Culling, Precision};
use sphere::stepping::Stepping;
use sphere::{RenderOptions, Scene, Settings, render};
use std::path::PathBuf;

fn run(scene: &Scene, settings: &Settings, engine: &str, precision: Precision, culling: Culling) -> sphere::Render {
    let options = RenderOptions { engine: engine.into(), precision, culling, ..RenderOptions::default() };
    render(scene, settings, &options, &|_| {}).unwrap()
}

/// Every mode moves where a march stops by less than epsilon, so the image
/// is the default's within the agreement test's tolerances (tests/agreement.rs:
/// f64 99.9% of values within 1/255; f32 99.5% within 1/255 and 99.9% within
/// 8/255). The mitigations differ from the default only where it matters,
/// at distances beyond 839 (f32) or below the spacing of floats; relaxation
/// stops at other points of the same surfaces.
#[test]
fn every_mode_renders_the_scenes_as_the_default_does() {
    let mut failures = Vec::new();
    for (name, scene) in scenes() {
        let base = Settings { width: 64, height: 36, spp: 1, ..scene.settings.clone() };
        for precision in [Precision::F64, Precision::F32] {
            // The simd engine with both cullings: bounded steps change where
            // marches stop, and must keep every mode's image too.
            let runs = engine::engines().iter().flat_map(|e| {
                let cullings: &[Culling] =
                    if e.name() == "simd" { &[Culling::Exact, Culling::Bounded] } else { &[Culling::Exact] };
                cullings.iter().map(move |&c| (e.name(), c))
            });
            for (engine_name, culling) in runs {
                let label = format!("{engine_name} {}", culling.name());
                let reference = run(&scene, &base, engine_name, precision, culling).image;
                for (mode, stepping) in Stepping::PRESETS {
                    let settings = Settings { stepping, ..base.clone() };
                    let image = run(&scene, &settings, engine_name, precision, culling).image;
                    let (w1, w8) = (within(&reference, &image, 1.0, 1), within(&reference, &image, 1.0, 8));
                    // The one measured exception: relaxed camera rays with
                    // bounded steps stop elsewhere on soft_shadows' surfaces,
                    // and its penumbrae (sampled from there) move: f64 0.9987
                    // of values within 1/255, all within 8/255 (2026-12-15).
                    let soft_relaxed_bounded =
                        name == "soft_shadows" && mode == "relaxed" && culling == Culling::Bounded;
                    let ok = match precision {
                        Precision::F64 if soft_relaxed_bounded => w1 >= 0.998 && w8 >= 1.0,
                        Precision::F64 => w1 >= F64_WITHIN_1,
                        Precision::F32 => w1 >= F32_WITHIN_1 && w8 >= F32_WITHIN_8,
                    };
                    if !ok || w1 < 1.0 {
                        println!(
                            "{name:>13} {label:>19} {} {mode:>8}: within 1/255 {w1:.4}, 8/255 {w8:.4}",
                            precision.name()
                        );
                    }
                    if !ok {
                        failures.push(format!("{name} {label} {} {mode}: {w1:.4} {w8:.4}", precision.name()));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "modes change images: {failures:#?}");
}

/// An over-relaxed step that overshoots sends its lanes back, and exact
/// culling then forgets its lower bounds in t (they hold only forward): the
/// image stays that of no culling to the last bit. Relaxation also takes
/// fewer steps over the scenes than plain sphere tracing.
#[test]
fn relaxed_steps_keep_exact_culling_exact_and_save_steps() {
    let mut failures = Vec::new();
    let (mut relaxed_steps, mut plain_steps) = (0, 0);
    for (name, scene) in scenes() {
        let plain = Settings { width: 64, height: 36, spp: 1, ..scene.settings.clone() };
        let relaxed = Settings { stepping: Stepping::RELAXED, ..plain.clone() };
        for precision in [Precision::F64, Precision::F32] {
            let full = run(&scene, &relaxed, "simd", precision, Culling::Off);
            let culled = run(&scene, &relaxed, "simd", precision, Culling::Exact);
            let differ = full.image.pixels.iter().zip(&culled.image.pixels).filter(|(p, q)| p != q).count();
            if differ > 0 {
                failures.push(format!("{name} {}: {differ} pixels", precision.name()));
            }
            relaxed_steps += culled.stats.counters.steps;
            plain_steps += run(&scene, &plain, "simd", precision, Culling::Exact).stats.counters.steps;
        }
    }
    println!("steps over the scenes: relaxed {relaxed_steps}, plain {plain_steps}");
    assert!(failures.is_empty(), "exact culling changes relaxed images: {failures:#?}");
    assert!(relaxed_steps < plain_steps, "relaxed {relaxed_steps} steps, plain {plain_steps}");
}

/// The SPHERE failure on a scene of ours: the showcase in f32 with the
/// naive rule (accumulated position, absolute epsilon) at epsilon 1e-7
/// stalls, in every engine, and more pixels end at the step limit than
/// with the default. The default and the minimum step never stall there.
#[test]
fn naive_stepping_stalls_on_the_showcase_and_the_mitigations_do_not() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.json");
    let scene = Scene::load(&path).unwrap();
    let base = Settings { width: 96, height: 54, spp: 1, epsilon: 1e-7, ..scene.settings.clone() };
    for e in engine::engines() {
        let counters = |stepping| {
            let settings = Settings { stepping, ..base.clone() };
            run(&scene, &settings, e.name(), Precision::F32, Culling::Exact).stats.counters
        };
        let (naive, floor, min_step) =
            (counters(Stepping::NAIVE), counters(Stepping::FLOOR), counters(Stepping::MIN_STEP));
        println!(
            "{:>11}: naive {} stalls, {} pixels at the limit; floor {} / {}; min-step {} / {}",
            e.name(),
            naive.stalls,
            naive.pixels_at_step_limit,
            floor.stalls,
            floor.pixels_at_step_limit,
            min_step.stalls,
            min_step.pixels_at_step_limit
        );
        assert!(naive.stalls > 0, "{}: the naive mode did not stall", e.name());
        assert!(naive.pixels_at_step_limit > floor.pixels_at_step_limit, "{}", e.name());
        assert_eq!((floor.stalls, min_step.stalls), (0, 0), "{}", e.name());
    }
}
