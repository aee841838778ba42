//! Property tests: random small scenes, written as JSON text and loaded
//! through `Scene::from_json` (so the parser is exercised too), rendered at
//! 16x9 by every engine in both precisions.
//!
//! A scene has 1–6 objects of any kind the format has (sphere, plane, box,
//! torus, cone, octahedron, boxframe, mandelbulb) with random positions in
//! [−4, 4]³ (planes: 9 in 10 turned to have the camera on their positive
//! side), sizes, rotations (often the identity, which the `simd` engine
//! specializes) and materials (half of them mirrors); 0–2 point lights in
//! [−10, 10]³; a camera 1 to 15 units away in any direction from a point
//! within 1 (per axis) of one of the objects, looking at that point, with a
//! random fov and roll; spp 1 or 2, 0–3 bounces, no, hard or soft shadows.
//! The rest is the default settings (epsilon 1e-4, 1,000 steps, max
//! distance 100, the epsilon floor).
//!
//! Properties:
//! - `renders_are_sane`: every render finishes and passes `common::check`
//!   (no NaN or infinite rgb or normal, depth finite exactly on hits, ids
//!   in range, unit or zero normals, every pixel's steps within `max_steps`
//!   times the rays a pixel can trace, the pixels' steps and stalls adding
//!   up to the counters); nothing stalls, in f64 or f32.
//! - `f32_agrees_with_f64`: per engine, on pixels whose centre ray hit the
//!   same object in both precisions, the shares of 8-bit channel values
//!   within 1/255 and within 8/255 of f64 are at least [`F32_CASE`]
//!   ([`F32_CASE_MANDELBULB`] with a Mandelbulb in the scene), unless at
//!   most two pixels' values ([`SLACK`]) are off.
//! - `f32_agrees_with_f64_over_a_fixed_set_of_scenes` (a plain test): the
//!   same shares over all same-object pixels of [`FIXED_SCENES`] seeded
//!   scenes and all engines, at least [`F32_FIXED`] and
//!   [`F32_FIXED_MANDELBULB`]: the bulk of the pixels held tightly, where a
//!   per-case bound has to let the rare far-off case through.
//! - `f64_engines_agree`: every engine's f64 image has at least
//!   `F64_WITHIN_1` (0.999, the bound of `tests/agreement.rs`) of its
//!   channel values within 1/255 of the baseline's.
//! - `culling_off_is_exact`: the simd engine without culling renders
//!   exactly (every layer, to the bit) the image it renders with exact
//!   culling, in f64 and in f32.
//!
//! Measured (2026-12-15, release, 2 cores):
//! - f32 against f64 per case, 4 runs of 5,000 cases x 3 engines (two
//!   before and two after commit c110dc8, which floored the normals' step
//!   and the ray offsets): the worst case with more than two pixels off
//!   had, without a Mandelbulb, 0.638 of its values within 1/255 and 0.964
//!   within 8/255; with one, 0.25 and 0.687. The bounds are those less 0.2,
//!   rounded down to 0.05. Over all cases of a run: 0.9987–0.9990 within
//!   1/255 and 0.99989–0.99993 within 8/255 without a Mandelbulb,
//!   0.9927–0.9957 and 0.9980–0.9988 with one. The far-off cases are f32
//!   normals (central differences lose digits where the SDF is far from 0,
//!   and at |p| of tens of units), lights edge-on to a face (n·l changes
//!   sign with the normal's rounding), and the Mandelbulb, whose estimator
//!   and normals are ill-conditioned (`docs/shading.md`). Two of them are
//!   scenes in `tests/stress/`.
//! - The fixed set: 0.99967 within 1/255 and 0.99995 within 8/255 without
//!   a Mandelbulb (109,206 values), 0.99292 and 0.99637 with one (52,956).
//!   The bounds allow about 5 times the measured share off (6 and 10 times
//!   without, 3 times with a Mandelbulb).
//! - `f64_engines_agree` fails with a Mandelbulb and another object in the
//!   scene: the `algorithmic` engine's closest-object cache treats the
//!   estimator as a 1-Lipschitz bound (see the regression scene
//!   `tests/stress/regression_algorithmic_cache_trusts_the_mandelbulb_estimator.json`).
//!   With the algorithmic engine left out of Mandelbulb scenes (a local
//!   experiment, not in this file) 2 x 10,000 cases passed.
//! - `renders_are_sane`, `culling_off_is_exact`: no failure in 5,000 cases.
//!
//! Cases: [`DEFAULT_CASES`] per property (the whole file takes about 15 s
//! with `cargo test --release` on 2 cores), or `SPHERE_PROPTEST_CASES=N`,
//! drawn from the fixed seed [`DEFAULT_SEED`] (the same cases on every run;
//! `SPHERE_PROPTEST_SEED=random` or `=N` to draw others, see [`config`]).
//! Failures are saved to `tests/properties.proptest-regressions`
//! (proptest's default), which is committed, and replayed first on every
//! run; each shrunk failure found so far is also a scene in `tests/stress/`
//! (see `tests/stress.rs`).

mod common;

use common::{Agreement, F64_WITHIN_1, agreement, check, within};
use glam::DVec3;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, RngSeed, TestRng, TestRunner};
use sphere::engine::{self, Culling, Precision};
use sphere::rotation::RotationConvention;
use sphere::{RenderOptions, Scene, render};
use std::fmt::Write;

/// Cases per property when `SPHERE_PROPTEST_CASES` is not set.
const DEFAULT_CASES: u32 = 512;

/// f32 against f64 on same-object pixels, per random case: least shares of
/// 8-bit channel values within 1/255 and within 8/255, for scenes without
/// and with a Mandelbulb; a case also passes with at most two pixels' worth
/// of values off ([`SLACK`]). See the module comment for the measurements.
const F32_CASE: (f64, f64) = (0.4, 0.75);
const F32_CASE_MANDELBULB: (f64, f64) = (0.05, 0.45);
/// Two pixels' channel values.
const SLACK: usize = 6;
/// The same over a fixed set of [`FIXED_SCENES`] scenes (seeded), all
/// engines, all same-object pixels together.
const F32_FIXED: (f64, f64) = (0.998, 0.9995);
const F32_FIXED_MANDELBULB: (f64, f64) = (0.98, 0.99);
const FIXED_SCENES: usize = 300;

/// The seed of the random cases when `SPHERE_PROPTEST_SEED` is not set.
const DEFAULT_SEED: u64 = 19;

/// The properties' configuration: [`DEFAULT_CASES`] cases drawn from
/// [`DEFAULT_SEED`], so that the test command runs the same cases every
/// time (a rare failing case drawn at random would fail CI on a commit that
/// did not cause it, as the Mandelbulb case of docs/mutants.md could).
/// To explore, `SPHERE_PROPTEST_SEED=random` draws a fresh seed and a number
/// sets one; the seed is printed, and shown with a failure's output.
fn config() -> ProptestConfig {
    let cases = std::env::var("SPHERE_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(DEFAULT_CASES);
    let seed = match std::env::var("SPHERE_PROPTEST_SEED").as_deref() {
        Err(_) => DEFAULT_SEED,
        Ok("random") => {
            use std::hash::{BuildHasher, Hasher};
            std::collections::hash_map::RandomState::new().build_hasher().finish()
        }
        Ok(v) => v.parse().unwrap_or_else(|_| panic!("SPHERE_PROPTEST_SEED={v}: give a number or \"random\"")),
    };
    println!("SPHERE_PROPTEST_SEED={seed} SPHERE_PROPTEST_CASES={cases}");
    ProptestConfig { cases, rng_seed: RngSeed::Fixed(seed), ..ProptestConfig::default() }
}

type V3 = [f64; 3];

#[derive(Clone, Debug)]
enum Kind {
    Sphere {
        radius: f64,
    },
    /// `outside`: turned so that the camera is on its positive side (else
    /// the camera may be inside the half-space, where every ray hits at 0).
    Plane {
        normal: V3,
        displacement: f64,
        outside: bool,
    },
    Box {
        extents: V3,
    },
    Torus {
        r1: f64,
        r2: f64,
    },
    Cone {
        r_bottom: f64,
        r_top: f64,
        half_height: f64,
    },
    Octahedron {
        s: f64,
    },
    BoxFrame {
        extents: V3,
        thickness: f64,
    },
    Mandelbulb {
        power: f64,
        iterations: u32,
    },
}

#[derive(Clone, Debug)]
struct Object {
    kind: Kind,
    position: V3,
    rotation: V3,
    color: V3,
    reflection: f64,
    shininess: f64,
}

#[derive(Clone, Debug)]
struct Desc {
    fov: f64,
    camera: V3,
    target: V3,
    roll: f64,
    lights: Vec<(V3, f64)>,
    objects: Vec<Object>,
    spp: u32,
    max_depth: u32,
    /// 0 none, 1 hard, 2 soft with `soft_k`.
    shadows: u8,
    soft_k: f64,
}

fn v(a: V3) -> String {
    format!("[{}, {}, {}]", a[0], a[1], a[2])
}

impl Desc {
    /// The camera's course-convention angles for looking from `camera` at
    /// `target`: the view direction is (sin β, cos β sin α, cos β cos α).
    fn camera_rotation(&self) -> V3 {
        let d: Vec<f64> = (0..3).map(|i| self.target[i] - self.camera[i]).collect();
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let (x, y, z) = (d[0] / len, d[1] / len, d[2] / len);
        [y.atan2(z).to_degrees(), x.clamp(-1.0, 1.0).asin().to_degrees(), self.roll]
    }

    fn has_mandelbulb(&self) -> bool {
        self.objects.iter().any(|o| matches!(o.kind, Kind::Mandelbulb { .. }))
    }

    /// The kinds, mirrors and shadows of the scene, for the printed figures.
    fn summary(&self) -> String {
        let kinds: Vec<String> = self
            .objects
            .iter()
            .map(|o| {
                let kind = format!("{:?}", o.kind);
                let kind = kind.split([' ', '{']).next().unwrap_or_default().to_lowercase();
                if o.reflection > 0.0 { format!("{kind}*") } else { kind }
            })
            .collect();
        format!(
            "{} lights, shadows {}, spp {}, depth {}: {}",
            self.lights.len(),
            self.shadows,
            self.spp,
            self.max_depth,
            kinds.join(" ")
        )
    }

    fn json(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "{{\"camera\": {{\"fov\": {}, \"position\": {}, \"rotation\": {}}},\n \"pointlights\": [",
            self.fov,
            v(self.camera),
            v(self.camera_rotation())
        );
        for (i, (p, e)) in self.lights.iter().enumerate() {
            let sep = if i > 0 { ", " } else { "" };
            let _ = write!(s, "{sep}{{\"position\": {}, \"emission\": {}}}", v(*p), v([*e; 3]));
        }
        s.push_str("],\n \"objects\": [");
        for (i, o) in self.objects.iter().enumerate() {
            let params = match &o.kind {
                Kind::Sphere { radius } => format!("\"kind\": \"sphere\", \"params\": {{\"radius\": {radius}}}"),
                Kind::Plane { normal, displacement, .. } => format!(
                    "\"kind\": \"plane\", \"params\": {{\"normal\": {}, \"displacement\": {displacement}}}",
                    v(*normal)
                ),
                Kind::Box { extents } => format!("\"kind\": \"box\", \"params\": {{\"extents\": {}}}", v(*extents)),
                Kind::Torus { r1, r2 } => format!("\"kind\": \"torus\", \"params\": {{\"r1\": {r1}, \"r2\": {r2}}}"),
                Kind::Cone { r_bottom, r_top, half_height } => {
                    format!("\"kind\": \"cone\", \"params\": [{r_bottom}, {r_top}, {half_height}]")
                }
                Kind::Octahedron { s } => format!("\"kind\": \"octahedron\", \"params\": {{\"s\": {s}}}"),
                Kind::BoxFrame { extents, thickness } => format!(
                    "\"kind\": \"boxframe\", \"params\": {{\"extents\": {}, \"thickness\": {thickness}}}",
                    v(*extents)
                ),
                Kind::Mandelbulb { power, iterations } => format!(
                    "\"kind\": \"mandelbulb\", \"params\": {{\"power\": {power}, \"iterations\": {iterations}}}"
                ),
            };
            let sep = if i > 0 { ",\n  " } else { "\n  " };
            let _ = write!(
                s,
                "{sep}{{{params}, \"position\": {}, \"rotation\": {}, \"color\": {}, \"reflection\": {}, \"shininess\": {}}}",
                v(o.position),
                v(o.rotation),
                v(o.color),
                o.reflection,
                o.shininess
            );
        }
        let shadows = match self.shadows {
            0 => "\"shadows\": \"none\"".to_string(),
            1 => "\"shadows\": \"hard\"".to_string(),
            _ => format!("\"shadows\": \"soft\", \"soft_k\": {}", self.soft_k),
        };
        let _ = write!(
            s,
            "],\n \"render\": {{\"width\": 16, \"height\": 9, \"spp\": {}, \"max_depth\": {}, {shadows}}}}}\n",
            self.spp, self.max_depth
        );
        s
    }

    fn scene(&self) -> Scene {
        let json = self.json();
        Scene::from_json(&json, "random.json").unwrap_or_else(|e| panic!("{e}\n{json}"))
    }
}

fn v3(lo: f64, hi: f64) -> impl Strategy<Value = V3> {
    prop::array::uniform3(lo..hi)
}

fn kind() -> impl Strategy<Value = Kind> {
    let radius = || prop_oneof![Just(0.0), 0.0..2.0];
    prop_oneof![
        (0.05..2.0).prop_map(|radius| Kind::Sphere { radius }),
        // A unit normal from two angles (the loader normalises it again).
        (0.0..std::f64::consts::TAU, -1.0..1.0f64, -3.0..3.0, prop::bool::weighted(0.9)).prop_map(
            |(phi, z, displacement, outside)| {
                let r = (1.0 - z * z).sqrt();
                Kind::Plane { normal: [r * phi.cos(), z, r * phi.sin()], displacement, outside }
            }
        ),
        v3(0.05, 2.0).prop_map(|extents| Kind::Box { extents }),
        (0.1..2.0, 0.02..1.0).prop_map(|(r1, r2)| Kind::Torus { r1, r2 }),
        (radius(), radius(), 0.05..2.0).prop_map(|(r_bottom, r_top, half_height)| {
            // Both radii 0 is not a cone.
            let r_bottom = if r_bottom + r_top < 0.01 { r_bottom + 0.5 } else { r_bottom };
            Kind::Cone { r_bottom, r_top, half_height }
        }),
        (0.1..2.0).prop_map(|s| Kind::Octahedron { s }),
        (v3(0.1, 2.0), 0.05..0.95).prop_map(|(extents, f)| {
            let thickness = f * extents.iter().copied().fold(f64::INFINITY, f64::min);
            Kind::BoxFrame { extents, thickness }
        }),
        (2.0..10.0, 1u32..13).prop_map(|(power, iterations)| Kind::Mandelbulb { power, iterations }),
    ]
}

fn object() -> impl Strategy<Value = Object> {
    (
        kind(),
        v3(-4.0, 4.0),
        prop_oneof![Just([0.0; 3]), v3(-180.0, 180.0)],
        v3(0.0, 1.0),
        prop_oneof![Just(0.0), 0.0..1.0],
        0.0..100.0,
    )
        .prop_map(|(kind, position, rotation, color, reflection, shininess)| Object {
            kind,
            position,
            rotation,
            color,
            reflection,
            shininess,
        })
}

fn desc() -> impl Strategy<Value = Desc> {
    (
        (10.0..120.0, v3(-1.0, 1.0), any::<prop::sample::Index>(), prop_oneof![Just(0.0), -30.0..30.0]),
        // The camera's direction from its target (two angles) and distance.
        (0.0..std::f64::consts::TAU, -1.0..1.0f64, 1.0..15.0),
        prop::collection::vec((v3(-10.0, 10.0), 0.0..30.0), 0..=2),
        prop::collection::vec(object(), 1..=6),
        (1u32..=2, 0u32..=3, 0u8..=2, 1.0..32.0),
    )
        .prop_map(
            |(
                (fov, offset, looked_at, roll),
                (phi, z, distance),
                lights,
                objects,
                (spp, max_depth, shadows, soft_k),
            )| {
                // Look at one of the objects (near it: the offset), from
                // anywhere around it, so that most images show something.
                let centre = objects[looked_at.index(objects.len())].position;
                let target: V3 = std::array::from_fn(|i| centre[i] + offset[i]);
                let r = (1.0 - z * z).sqrt();
                let towards = [r * phi.cos(), z, r * phi.sin()];
                let camera: V3 = std::array::from_fn(|i| target[i] + distance * towards[i]);
                let mut objects = objects;
                for o in &mut objects {
                    if let Kind::Plane { normal, displacement, outside: true } = &mut o.kind {
                        let w = RotationConvention::Course.world_to_local(DVec3::from(o.rotation));
                        let local = w * (DVec3::from(camera) - DVec3::from(o.position));
                        if DVec3::from(*normal).dot(local) < *displacement {
                            *normal = normal.map(|c| -c);
                            *displacement = -*displacement;
                        }
                    }
                }
                Desc { fov, camera, target, roll, lights, objects, spp, max_depth, shadows, soft_k }
            },
        )
}

/// The f32 image of `engine` against its f64 image on same-object pixels,
/// within 1/255 and within 8/255.
fn f32_against_f64(scene: &Scene, engine: &str) -> (Agreement, Agreement) {
    let f64 = render_with(scene, engine, Precision::F64, Culling::Exact).image;
    let f32 = render_with(scene, engine, Precision::F32, Culling::Exact).image;
    (agreement(&f32, &f64, 1.0, 1), agreement(&f32, &f64, 1.0, 8))
}

/// [`FIXED_SCENES`] scenes of the strategy, the same on every run.
fn fixed_scenes() -> Vec<Desc> {
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[96; 32]);
    let mut runner = TestRunner::new_with_rng(ProptestConfig::default(), rng);
    (0..FIXED_SCENES).map(|_| desc().new_tree(&mut runner).unwrap().current()).collect()
}

/// f32 against f64 over the fixed set: each share over all same-object
/// pixels of all scenes and engines together, without and with a
/// Mandelbulb. A per-case bound has to allow the rare far-off case; this
/// one holds the bulk of the pixels to a tight bound.
#[test]
fn f32_agrees_with_f64_over_a_fixed_set_of_scenes() {
    // [without, with a Mandelbulb] x (values, off by 1/255, off by 8/255)
    let mut sums = [(0usize, 0usize, 0usize); 2];
    for desc in fixed_scenes() {
        let scene = desc.scene();
        for e in engine::engines() {
            let (a1, a8) = f32_against_f64(&scene, e.name());
            let sum = &mut sums[usize::from(desc.has_mandelbulb())];
            sum.0 += a1.channels;
            sum.1 += a1.off;
            sum.2 += a8.off;
        }
    }
    let mut failures = Vec::new();
    for ((values, off1, off8), (name, (bound_1, bound_8))) in
        sums.into_iter().zip([("without", F32_FIXED), ("with", F32_FIXED_MANDELBULB)])
    {
        let share = |off: usize| 1.0 - off as f64 / values.max(1) as f64;
        let (w1, w8) = (share(off1), share(off8));
        println!(
            "{FIXED_SCENES} scenes, {name} a Mandelbulb: {values} values, within 1/255 {w1:.5}, within 8/255 {w8:.5}"
        );
        if w1 < bound_1 || w8 < bound_8 {
            failures.push(format!("{name} a Mandelbulb: {w1:.5} < {bound_1} or {w8:.5} < {bound_8}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

fn render_with(scene: &Scene, engine: &str, precision: Precision, culling: Culling) -> sphere::Render {
    let options = RenderOptions { engine: engine.into(), precision, culling, ..RenderOptions::default() };
    render(scene, &scene.settings, &options, &|_| {}).unwrap()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn renders_are_sane(desc in desc()) {
        let scene = desc.scene();
        for e in engine::engines() {
            for (precision, culling) in [Precision::F64, Precision::F32]
                .into_iter()
                .flat_map(|p| [(p, Culling::DEFAULT), (p, Culling::Exact)])
            {
                if e.name() != "simd" && culling != Culling::DEFAULT {
                    continue;
                }
                let r = render_with(&scene, e.name(), precision, culling);
                let c = r.stats.counters;
                let bad = check(&scene, &scene.settings, &r.image, &c);
                prop_assert!(bad.is_empty(), "{} {}: {bad:#?}\n{}", e.name(), precision.name(), desc.json());
                prop_assert_eq!(c.stalls, 0, "{} {} stalled\n{}", e.name(), precision.name(), desc.json());
            }
        }
    }

    #[test]
    fn f32_agrees_with_f64(desc in desc()) {
        let scene = desc.scene();
        let (bound_1, bound_8) = if desc.has_mandelbulb() { F32_CASE_MANDELBULB } else { F32_CASE };
        for e in engine::engines() {
            let (a1, a8) = f32_against_f64(&scene, e.name());
            println!(
                "f32 vs f64 {}: {} same-object pixels, {} values, {} off by more than 1/255, {} by more than 8/255 ({})",
                e.name(),
                a1.pixels,
                a1.channels,
                a1.off,
                a8.off,
                desc.summary()
            );
            if a1.off > SLACK && a1.share() < 0.95 || a8.off > SLACK && a8.share() < 0.99 {
                println!("  far off in:\n{}", desc.json());
            }
            let ok = |a: Agreement, bound: f64| a.off <= SLACK || a.share() >= bound;
            prop_assert!(
                ok(a1, bound_1) && ok(a8, bound_8),
                "{}: f32 within 1/255 of f64 {:.4}, within 8/255 {:.4}, on {} pixels\n{}",
                e.name(),
                a1.share(),
                a8.share(),
                a1.pixels,
                desc.json()
            );
        }
    }

    #[test]
    fn f64_engines_agree(desc in desc()) {
        let scene = desc.scene();
        let reference = render_with(&scene, "baseline", Precision::F64, Culling::Exact).image;
        for e in engine::engines().iter().filter(|e| e.name() != "baseline") {
            let image = render_with(&scene, e.name(), Precision::F64, Culling::Exact).image;
            let w1 = within(&reference, &image, 1.0, 1);
            prop_assert!(w1 >= F64_WITHIN_1, "{}: within 1/255 of baseline {w1:.4}\n{}", e.name(), desc.json());
        }
    }

    #[test]
    fn culling_off_is_exact(desc in desc()) {
        let scene = desc.scene();
        for precision in [Precision::F64, Precision::F32] {
            let on = render_with(&scene, "simd", precision, Culling::Exact).image;
            let off = render_with(&scene, "simd", precision, Culling::Off).image;
            let differ: Vec<_> = on.pixels.iter().zip(&off.pixels).enumerate().filter(|(_, (p, q))| p != q).collect();
            prop_assert!(
                differ.is_empty(),
                "{}: {} pixels differ, first {:?}\n{}",
                precision.name(),
                differ.len(),
                differ.first(),
                desc.json()
            );
        }
    }
}
