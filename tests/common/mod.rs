//! What the stress suite (`tests/stress.rs`) and the property tests
//! (`tests/properties.rs`) check of every render, and the agreement
//! tolerances and scene list that `tests/agreement.rs` and
//! `tests/stepping.rs` share.

#![allow(dead_code)]

use sphere::settings::Shadows;
use sphere::stats::Counters;
use sphere::{Image, Scene, Settings};

/// f64 engines against the baseline: least share of 8-bit channel values
/// within 1/255 (the bound of `tests/agreement.rs`).
pub const F64_WITHIN_1: f64 = 0.999;
/// f32 engines: shares of channel values within 1/255 and within 8/255 of
/// the f64 baseline. First measurement (80x45, all scenes, 2026-12-12): worst
/// 0.9992 within 1/255 (reflective) and 0.9996 within 8/255 (showcase); the
/// bounds keep a margin of a few pixels. A wrong f32 path misses them by far.
pub const F32_WITHIN_1: f64 = 0.995;
pub const F32_WITHIN_8: f64 = 0.999;

/// Every scene of `scenes/`, by file stem, sorted.
pub fn scenes() -> Vec<(String, Scene)> {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), Scene::load(&p).unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// Share of 8-bit channel values within `tol`/255 over the whole image.
pub fn within(a: &Image, b: &Image, exposure: f64, tol: i32) -> f64 {
    let (x, y) = (sphere::output::srgb8(a, exposure), sphere::output::srgb8(b, exposure));
    x.iter().zip(&y).filter(|(p, q)| (**p as i32 - **q as i32).abs() <= tol).count() as f64 / x.len() as f64
}

/// The most rays one pixel can trace: per sample a camera ray and up to
/// `max_depth` reflection rays (if anything reflects), each hit sending a
/// shadow ray to every light (unless shadows are off); and one more camera
/// ray for the AOVs when spp is even.
pub fn rays_per_pixel(scene: &Scene, s: &Settings) -> u64 {
    let reflects = scene.objects.iter().any(|o| o.material.reflection > 0.0);
    let bounces = 1 + if reflects { s.max_depth as u64 } else { 0 };
    let shadow = if s.shadows == Shadows::None { 0 } else { scene.lights.len() as u64 };
    let samples = (s.spp * s.spp) as u64;
    samples * bounces * (1 + shadow) + u64::from(s.spp.is_multiple_of(2))
}

/// Everything wrong with one render, as messages.
pub fn check(scene: &Scene, s: &Settings, image: &Image, c: &Counters) -> Vec<String> {
    let mut bad = Vec::new();
    let max = s.max_steps as u64 * rays_per_pixel(scene, s);
    let n = scene.objects.len() as f32;
    let (mut steps, mut stalls) = (0u64, 0u64);
    for (i, p) in image.pixels.iter().enumerate() {
        let (x, y) = (i % image.width as usize, i / image.width as usize);
        let mut fail = |what: &str| {
            if bad.len() < 8 {
                bad.push(format!("pixel ({x}, {y}): {what}: {p:?}"));
            }
        };
        if !p.rgb.iter().chain(&p.normal).all(|v| v.is_finite()) {
            fail("rgb or normal not finite");
        }
        let hit = p.object_id >= 0.0;
        if p.object_id != -1.0 && !(hit && p.object_id < n && p.object_id.fract() == 0.0) {
            fail("object id neither -1 nor an object");
        }
        let depth_ok = if hit { p.depth.is_finite() && p.depth >= 0.0 } else { p.depth == f32::INFINITY };
        if !depth_ok {
            fail("depth not finite on a hit or not +inf on a miss");
        }
        let len = p.normal.iter().map(|v| v * v).sum::<f32>().sqrt();
        if !(len == 0.0 || (len - 1.0).abs() < 1e-3) || !hit && len != 0.0 {
            fail("normal neither unit nor zero");
        }
        if !(p.steps >= 0.0 && p.steps as u64 <= max && p.steps.fract() == 0.0) {
            fail(&format!("steps beyond max_steps x rays per pixel = {max}"));
        }
        if !(p.stalls >= 0.0 && p.stalls <= p.steps) {
            fail("more stalls than steps");
        }
        steps += p.steps as u64;
        stalls += p.stalls as u64;
    }
    if steps != c.steps || stalls != c.stalls {
        bad.push(format!("pixels add up to {steps} steps, {stalls} stalls; counters say {} and {}", c.steps, c.stalls));
    }
    bad
}

/// How closely an f32 image follows an f64 one on the pixels whose centre
/// ray hit the same object in both.
#[derive(Clone, Copy, Debug)]
pub struct Agreement {
    /// Pixels whose centre ray hit the same object in both images.
    pub pixels: usize,
    /// Their 8-bit channel values (3 a pixel).
    pub channels: usize,
    /// Of those, the values more than `tol`/255 apart.
    pub off: usize,
}

impl Agreement {
    /// The share of channel values within the tolerance (1 with none).
    pub fn share(&self) -> f64 {
        if self.channels == 0 { 1.0 } else { 1.0 - self.off as f64 / self.channels as f64 }
    }
}

/// Compares 8-bit channel values of `a` and `b` within `tol`/255 on pixels
/// whose centre ray hit the same object in both.
pub fn agreement(a: &Image, b: &Image, exposure: f64, tol: i32) -> Agreement {
    let (x, y) = (sphere::output::srgb8(a, exposure), sphere::output::srgb8(b, exposure));
    let mut r = Agreement { pixels: 0, channels: 0, off: 0 };
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        if p.object_id >= 0.0 && p.object_id == q.object_id {
            r.pixels += 1;
            for k in 3 * i..3 * i + 3 {
                r.channels += 1;
                r.off += usize::from((x[k] as i32 - y[k] as i32).abs() > tol);
            }
        }
    }
    r
}
