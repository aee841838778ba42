//! Every scene in `scenes/`: it renders cleanly at low resolution (no NaN,
//! no pixel at the step limit), and its image is pinned by an insta snapshot
//! of a hash plus a readable summary (per-object coverage and mean colour),
//! so that a change in the image shows up as a diff a person can read.

use serde::Serialize;
use sphere::{Image, Precision, RenderOptions, Scene, Settings, render};
use std::path::PathBuf;

fn scene_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(files.len() >= 12, "expected the showcase, one scene per kind and more in scenes/");
    files
}

fn small(settings: &Settings) -> Settings {
    Settings { width: 96, height: 54, spp: settings.spp.min(2), ..settings.clone() }
}

fn render_small(scene: &Scene, precision: Precision) -> (Image, sphere::Stats) {
    let options = RenderOptions { precision, ..RenderOptions::default() };
    let r = render(scene, &small(&scene.settings), &options, &|_| {}).unwrap();
    (r.image, r.stats)
}

fn stem(path: &std::path::Path) -> String {
    path.file_stem().unwrap().to_string_lossy().into_owned()
}

#[test]
fn every_scene_renders_cleanly() {
    for path in scene_files() {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for precision in [Precision::F64, Precision::F32] {
            let (image, stats) = render_small(&scene, precision);
            let name = format!("{} ({})", stem(&path), precision.name());
            for p in &image.pixels {
                assert!(p.rgb.iter().all(|c| c.is_finite() && *c >= 0.0), "{name}: pixel {:?}", p.rgb);
                assert!(p.normal.iter().all(|c| c.is_finite()), "{name}: normal {:?}", p.normal);
            }
            assert_eq!(stats.counters.pixels_at_step_limit, 0, "{name}: pixels at the step limit");
            let hits = image.pixels.iter().filter(|p| p.object_id >= 0.0).count();
            assert!(hits > 0, "{name}: the camera sees nothing");
        }
    }
}

#[derive(Serialize)]
struct ObjectSummary {
    id: usize,
    kind: &'static str,
    pixels: usize,
    mean_srgb: [u8; 3],
}

#[derive(Serialize)]
struct Summary {
    size: String,
    spp: u32,
    /// FNV-1a (64 bit) of the 8-bit sRGB image.
    hash: String,
    mean_srgb: [u8; 3],
    background_pixels: usize,
    /// Objects the centre rays hit, by index in the scene.
    objects: Vec<ObjectSummary>,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

fn mean(values: impl Iterator<Item = [u8; 3]>) -> [u8; 3] {
    let (mut sum, mut n) = ([0u64; 3], 0u64);
    for v in values {
        for c in 0..3 {
            sum[c] += v[c] as u64;
        }
        n += 1;
    }
    sum.map(|s| if n == 0 { 0 } else { ((s as f64) / n as f64).round() as u8 })
}

fn summarize(scene: &Scene, image: &Image, exposure: f64) -> Summary {
    let srgb = sphere::output::srgb8(image, exposure);
    let rgb_at = |i: usize| [srgb[3 * i], srgb[3 * i + 1], srgb[3 * i + 2]];
    let objects = (0..scene.objects.len())
        .filter_map(|id| {
            let idx: Vec<usize> = (0..image.pixels.len()).filter(|&i| image.pixels[i].object_id == id as f32).collect();
            (!idx.is_empty()).then(|| ObjectSummary {
                id,
                kind: scene.objects[id].shape.kind(),
                pixels: idx.len(),
                mean_srgb: mean(idx.iter().map(|&i| rgb_at(i))),
            })
        })
        .collect();
    Summary {
        size: format!("{}x{}", image.width, image.height),
        spp: small(&scene.settings).spp,
        hash: format!("{:016x}", fnv1a(&srgb)),
        mean_srgb: mean((0..image.pixels.len()).map(rgb_at)),
        background_pixels: image.pixels.iter().filter(|p| p.object_id < 0.0).count(),
        objects,
    }
}

/// The snapshots are of the baseline engine: its scalar code gives the same
/// bits on every x86-64 machine, while the default simd engine's bounded
/// culling picks candidates per packet, so its images move (by 1e-5 in
/// radiance, up to 121 steps a pixel on the showcase) with the packet width:
/// 4 lanes of f64 with AVX2, 8 with AVX-512. A snapshot recorded on one kind
/// of machine then failed on the other. The engines' agreement with each other
/// is tested in tests/agreement.rs.
#[test]
fn scene_snapshots() {
    for path in scene_files() {
        let scene = Scene::load(&path).unwrap();
        let options =
            RenderOptions { engine: "baseline".into(), precision: Precision::F64, ..RenderOptions::default() };
        let image = render(&scene, &small(&scene.settings), &options, &|_| {}).unwrap().image;
        let summary = summarize(&scene, &image, scene.settings.exposure);
        insta::assert_json_snapshot!(format!("scene_{}", stem(&path)), summary);
    }
}
