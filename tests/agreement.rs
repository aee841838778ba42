//! Every engine, in every precision, renders every scene in `scenes/` like
//! the `baseline` engine in f64.
//!
//! f64 engines must agree on at least 99.9% of pixels within 1/255 (8-bit
//! sRGB, per channel). f32 engines step in single precision, where marches
//! stop at slightly different points; near silhouettes and shadow edges a
//! pixel can then flip between objects. Their tolerance is measured (see
//! F32_WITHIN_1 and F32_WITHIN_8) rather than assumed.

mod common;

use common::{F32_WITHIN_1, F32_WITHIN_8, F64_WITHIN_1, scenes};
use sphere::engine::{self, Culling, Precision};
use sphere::stats::Counters;
use sphere::{Image, RenderOptions, Scene, Settings, render};

/// With the default culling (`Culling::DEFAULT`), as a user renders.
fn render_with(scene: &Scene, engine: &str, precision: Precision) -> Image {
    render_culled(scene, engine, precision, Culling::DEFAULT)
}

fn render_culled(scene: &Scene, engine: &str, precision: Precision, culling: Culling) -> Image {
    let settings = Settings { width: 80, height: 45, spp: 1, ..scene.settings.clone() };
    let options = RenderOptions { engine: engine.into(), precision, threads: None, culling, specialize: true };
    render(scene, &settings, &options, &|_| {}).unwrap().image
}

/// Every scene in both precisions, rendered by the simd engine without
/// culling and with `culling`: (scene, precision, full, culled).
fn culled_pairs(culling: Culling) -> impl Iterator<Item = (String, Precision, Image, Image)> {
    scenes().into_iter().flat_map(move |(name, scene)| {
        [Precision::F64, Precision::F32].map(|precision| {
            let full = render_culled(&scene, "simd", precision, Culling::Off);
            let culled = render_culled(&scene, "simd", precision, culling);
            (name.clone(), precision, full, culled)
        })
    })
}

/// Shares of channel values within 1/255 and 8/255, and the share of
/// pixels whose centre ray hit another object (edges).
fn compare(a: &Image, b: &Image) -> (f64, f64, f64) {
    let (x, y) = (sphere::output::srgb8(a, 1.0), sphere::output::srgb8(b, 1.0));
    let n = x.len() as f64;
    let within = |tol: i32| x.iter().zip(&y).filter(|(p, q)| (**p as i32 - **q as i32).abs() <= tol).count() as f64 / n;
    let edges = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| p.object_id != q.object_id).count() as f64;
    (within(1), within(8), edges / a.pixels.len() as f64)
}

#[test]
fn engines_agree_with_the_baseline() {
    let mut failures = Vec::new();
    for (name, scene) in scenes() {
        let reference = render_with(&scene, "baseline", Precision::F64);
        for e in engine::engines() {
            for precision in [Precision::F64, Precision::F32] {
                if e.name() == "baseline" && precision == Precision::F64 {
                    continue;
                }
                let image = render_with(&scene, e.name(), precision);
                let (w1, w8, edges) = compare(&reference, &image);
                println!(
                    "{name:>13} {:>11} {}: within 1/255 {:.4}, within 8/255 {:.4}, other object hit {:.4}",
                    e.name(),
                    precision.name(),
                    w1,
                    w8,
                    edges
                );
                let ok = match precision {
                    Precision::F64 => w1 >= F64_WITHIN_1,
                    Precision::F32 => w1 >= F32_WITHIN_1 && w8 >= F32_WITHIN_8,
                };
                if !ok {
                    failures.push(format!("{name} {} {}: {w1:.4} / {w8:.4}", e.name(), precision.name()));
                }
            }
        }
    }
    assert!(failures.is_empty(), "engines disagree with the baseline: {failures:#?}");
}

/// The bits of every layer of a pixel (so that −0 and NaN compare as the
/// files store them).
fn bits(p: &sphere::Pixel) -> [u32; 10] {
    let [r, g, b] = p.rgb.map(f32::to_bits);
    let [x, y, z] = p.normal.map(f32::to_bits);
    [r, g, b, x, y, z, p.depth.to_bits(), p.object_id.to_bits(), p.steps.to_bits(), p.stalls.to_bits()]
}

/// One integrator: every engine, with culling off and exact, renders the
/// baseline's image to the last bit (colour, depth, normal, id, steps,
/// stalls) in each precision, on every scene, at one sample per pixel and
/// at 2×2 (the extra centre ray of even spp), and counts the same rays and
/// steps; the `simd` engine without culling also counts the same SDF
/// evaluations (the closest-object cache of `algorithmic` and exact culling
/// exist to evaluate fewer).
#[test]
fn engines_render_the_baselines_image_to_the_bit() {
    let mut failures = Vec::new();
    for (name, scene) in scenes() {
        for spp in [1, 2] {
            let settings = Settings { width: 61, height: 34, spp, ..scene.settings.clone() };
            for precision in [Precision::F64, Precision::F32] {
                let run = |engine: &str, culling| {
                    let options =
                        RenderOptions { engine: engine.into(), precision, threads: None, culling, specialize: true };
                    render(&scene, &settings, &options, &|_| {}).unwrap()
                };
                let base = run("baseline", Culling::Off);
                let what = format!("{name} spp {spp} {} baseline", precision.name());
                failures.extend(occupancy_slips(&what, &base.stats.counters));
                for (engine, culling) in
                    [("algorithmic", Culling::Off), ("simd", Culling::Off), ("simd", Culling::Exact)]
                {
                    let what = format!("{name} spp {spp} {} {engine} culling {}", precision.name(), culling.name());
                    let r = run(engine, culling);
                    let differ =
                        base.image.pixels.iter().zip(&r.image.pixels).filter(|(p, q)| bits(p) != bits(q)).count();
                    let (b, c) = (&base.stats.counters, &r.stats.counters);
                    if differ > 0 {
                        failures.push(format!("{what}: {differ} pixels differ"));
                    }
                    if (c.primary_rays, c.shadow_rays, c.reflection_rays, c.steps)
                        != (b.primary_rays, b.shadow_rays, b.reflection_rays, b.steps)
                    {
                        failures.push(format!("{what}: rays or steps differ: {c:?} against {b:?}"));
                    }
                    let kind_steps = |c: &Counters| c.occupancy.map(|o| o.steps);
                    if kind_steps(c) != kind_steps(b) {
                        failures.push(format!("{what}: steps by kind of march differ: {c:?} against {b:?}"));
                    }
                    failures.extend(occupancy_slips(&what, c));
                    if engine == "simd" && culling == Culling::Off && c.sdf_evals != b.sdf_evals {
                        failures.push(format!("{what}: {} SDF evaluations against {}", c.sdf_evals, b.sdf_evals));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "engines disagree with the baseline: {failures:#?}");
}

/// What is wrong with the packet occupancy of counters `c` (nothing: empty):
/// each kind of march starts with as many live lanes as rays of its kind
/// were traced, has at most as many as its packets' lanes, and the kinds'
/// steps add up to the total.
fn occupancy_slips(what: &str, c: &Counters) -> Vec<String> {
    let mut slips = Vec::new();
    let [camera, shadow, reflection] = c.occupancy;
    if (camera.started, shadow.started, reflection.started) != (c.primary_rays, c.shadow_rays, c.reflection_rays) {
        slips.push(format!("{what}: marches started with other lanes than rays traced: {c:?}"));
    }
    let o = c.occupancy;
    if o.iter().map(|k| k.steps).sum::<u64>() != c.steps {
        slips.push(format!("{what}: the kinds of march do not add up to the totals: {c:?}"));
    }
    if o.iter().any(|k| k.started > k.lanes || k.steps > k.lane_slots) {
        slips.push(format!("{what}: more busy lanes than lanes: {c:?}"));
    }
    slips
}

/// Exact culling skips only objects a bound proves farther than the
/// nearest: every step is the full scene's distance, so images (colour,
/// depth, normal, id and step count) are those without culling to the last
/// bit, in both precisions.
#[test]
fn exact_culling_keeps_the_image_exactly() {
    let mut failures = Vec::new();
    for (name, precision, full, culled) in culled_pairs(Culling::Exact) {
        let differ = full.pixels.iter().zip(&culled.pixels).filter(|(p, q)| p != q).count();
        println!("{name:>13} simd {}: exact culling changes {differ} pixels", precision.name());
        if differ > 0 {
            let first = full.pixels.iter().zip(&culled.pixels).find(|(p, q)| p != q);
            failures.push(format!("{name} {}: {differ} pixels, first {first:?}", precision.name()));
        }
    }
    assert!(failures.is_empty(), "exact culling changes images: {failures:#?}");
}

/// Bounded culling also skips objects a step cannot reach, so steps are
/// longer (never past a surface) and a march stops at a slightly different
/// point within epsilon of the same surface: the image must stay that of
/// the full evaluation, with no pixel on another object. In f32, where a
/// march stops depends on the rounding of every step before, so a changed
/// step sequence moves pixels as much as f32 itself does: f32 images are
/// held to the f32 tolerance of the engines test (at 320x180 the
/// showcase's f32 image moved on 0.05% of channel values with culling,
/// 0.12% against the f64 baseline).
#[test]
fn bounded_culling_keeps_the_image() {
    let mut failures = Vec::new();
    for (name, precision, full, culled) in culled_pairs(Culling::Bounded) {
        let (w1, w8, edges) = compare(&full, &culled);
        println!("{name:>13} simd {}: culled vs full within 1/255 {w1:.4}, within 8/255 {w8:.4}", precision.name());
        let close = match precision {
            Precision::F64 => w1 >= F64_WITHIN_1,
            Precision::F32 => w1 >= F32_WITHIN_1 && w8 >= F32_WITHIN_8,
        };
        if !close || edges > 0.0 {
            failures.push(format!("{name} {}: {w1:.4}, other object {edges:.4}", precision.name()));
        }
    }
    assert!(failures.is_empty(), "bounded culling changes images: {failures:#?}");
}

/// Bounded steps leave out the convex object a shadow or reflection ray
/// starts on; a torus and a box frame are not convex, and their rays meet
/// them again: a mirror torus lying under the camera shows its inner wall in
/// its inner wall, and a mirror box frame its bars in its bars. Marking
/// them convex fails this test (measured when it was written: 0.983 within
/// 1/255).
#[test]
fn rays_leaving_a_concave_object_can_meet_it_again() {
    let scene = Scene::from_json(
        r#"{
          "camera": {"fov": 40, "position": {"x": 0, "y": 3, "z": -4}, "rotation": {"x": -35, "y": 0, "z": 0}},
          "pointlight": {"position": {"x": 2, "y": 8, "z": -3}, "emission": {"x": 40, "y": 40, "z": 40}},
          "objects": [
            {"kind": "torus", "position": {"x": -1.2, "y": 0, "z": 1}, "rotation": {"x": 0, "y": 0, "z": 0},
             "reflection": 0.8, "shininess": 30, "color": {"x": 0.9, "y": 0.4, "z": 0.2},
             "params": {"r1": 1.2, "r2": 0.45}},
            {"kind": "boxframe", "position": {"x": 1.5, "y": 0.5, "z": 1}, "rotation": {"x": 20, "y": 30, "z": 0},
             "reflection": 0.8, "shininess": 30, "color": {"x": 0.2, "y": 0.5, "z": 0.9},
             "params": {"extents": {"x": 1, "y": 1, "z": 1}, "thickness": 0.15}},
            {"kind": "plane", "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0},
             "reflection": 0, "shininess": 10, "color": {"x": 0.7, "y": 0.7, "z": 0.7},
             "params": {"normal": {"x": 0, "y": 1, "z": 0}, "displacement": -0.6}}
          ]
        }"#,
        "mirrors.json",
    )
    .unwrap();
    let settings = Settings { width: 160, height: 90, spp: 1, ..scene.settings.clone() };
    let render_culled = |culling| {
        let options = RenderOptions {
            engine: "simd".into(),
            precision: Precision::F64,
            threads: None,
            culling,
            specialize: true,
        };
        render(&scene, &settings, &options, &|_| {}).unwrap().image
    };
    let (full, bounded) = (render_culled(Culling::Off), render_culled(Culling::Bounded));
    let (w1, _, edges) = compare(&full, &bounded);
    println!("mirror torus and box frame: bounded vs full within 1/255 {w1:.5}, other object {edges:.5}");
    assert!(w1 >= F64_WITHIN_1 && edges == 0.0, "bounded steps change the self-reflections: {w1:.5}, {edges:.5}");
}

/// Specialization leaves out only work that contributes nothing (identity
/// rotations, shadow rays toward lights behind a surface, reflection rays
/// of surfaces that do not reflect, a zero specular term): images (colour,
/// depth, normal, id) are those of `--no-specialization` to the last bit,
/// in both precisions, on every scene and on one with the specular term
/// off; and it does leave work out (the steps AOV counts the steps of every
/// ray of a pixel, so it may only fall).
#[test]
fn specialization_keeps_the_image_exactly() {
    let mut cases = scenes();
    let (_, showcase) = cases.iter().find(|(name, _)| name == "showcase").expect("scenes/showcase.json").clone();
    let mut matte = showcase.clone();
    matte.settings.specular = 0.0;
    cases.push(("showcase, specular 0".into(), matte));
    let mut failures = Vec::new();
    let mut saved = 0;
    for (name, scene) in &cases {
        for precision in [Precision::F64, Precision::F32] {
            let settings = Settings { width: 80, height: 45, spp: 1, ..scene.settings.clone() };
            let run = |specialize| {
                let options = RenderOptions {
                    engine: "simd".into(),
                    precision,
                    threads: None,
                    culling: Culling::Exact,
                    specialize,
                };
                render(scene, &settings, &options, &|_| {}).unwrap()
            };
            let (on, off) = (run(true), run(false));
            let same = |p: &sphere::Pixel, q: &sphere::Pixel| {
                (p.rgb, p.depth, p.normal, p.object_id) == (q.rgb, q.depth, q.normal, q.object_id) && p.steps <= q.steps
            };
            let differ = on.image.pixels.iter().zip(&off.image.pixels).filter(|(p, q)| !same(p, q)).count();
            let rays = |r: &sphere::engine::Render| r.stats.counters.shadow_rays + r.stats.counters.reflection_rays;
            println!(
                "{name:>20} {}: {differ} pixels differ, rays {} against {}",
                precision.name(),
                rays(&on),
                rays(&off)
            );
            if differ > 0 {
                failures.push(format!("{name} {}: {differ} pixels", precision.name()));
            }
            assert!(rays(&on) <= rays(&off), "{name}: specialization traced more rays");
            saved += rays(&off) - rays(&on);
        }
    }
    assert!(failures.is_empty(), "specialization changes images: {failures:#?}");
    assert!(saved > 0, "specialization left no ray out on any scene");
}
