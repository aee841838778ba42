//! The `algorithmic` engine: the SPHERE paper's closest-object cache.
//!
//! After a full evaluation at t₀ the engine keeps the closest object and the
//! second-closest distance d₂. SDFs are 1-Lipschitz, so after travelling
//! s = t − t₀ no other object can be nearer than d₂ − s. While the closest
//! object's own distance stays below that (the paper's conditions (2)–(3)),
//! it is the scene distance and only that one object is evaluated;
//! otherwise all are evaluated again. The camera-origin evaluation is done
//! once per frame, and identity rotations are skipped. Images equal the
//! baseline's up to the rounding of the cache test. The Mandelbulb's
//! estimator is not 1-Lipschitz: the cache is not used while one is among
//! the other objects.

use super::{Engine, Job, Precision, render_by_bands};
use crate::error::Result;
use crate::film::Film;
use crate::instance::Instance;
use crate::integrator::{Integrator, Probe, Rays, SceneDistance};
use crate::real::Scalar;
use crate::sdf::Shape;
use crate::stats::Counters;
use crate::vector::Vec3;

pub struct Algorithmic;

impl Engine for Algorithmic {
    fn name(&self) -> &'static str {
        "algorithmic"
    }

    fn summary(&self) -> &'static str {
        "closest-object cache: evaluate only the nearest object while no other can be nearer"
    }

    fn render(&self, job: &Job, film: &mut Film) -> Result<Counters> {
        match job.precision {
            Precision::F64 => render_in::<super::F64>(job, film),
            Precision::F32 => render_in::<super::F32>(job, film),
        }
    }
}

/// The one integrator on packets of one ray (the cache is per ray), row by
/// row.
fn render_in<R: Scalar>(job: &Job, film: &mut Film) -> Result<Counters> {
    let scene = CachedScene::<R>::new(job);
    let integrator = Integrator::new(job.scene, job.settings, job.specialize, scene);
    let width = job.settings.width as usize;
    render_by_bands(job, film, 1, |y0, out| integrator.band::<R>(y0, width, out))
}

/// What a ray remembers from its last full evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Cache<R> {
    valid: bool,
    closest: usize,
    /// Second-smallest distance at the last full evaluation.
    second: R,
    /// t of the last full evaluation.
    t_full: R,
}

impl<R: Scalar> Cache<R> {
    fn empty() -> Self {
        Cache { valid: false, closest: usize::MAX, second: R::of(f64::INFINITY), t_full: R::of(0.0) }
    }
}

pub(crate) struct CachedScene<R> {
    objects: Vec<Instance<Shape>>,
    /// The objects whose SDF is not 1-Lipschitz (the Mandelbulb's
    /// estimator): the cache's bound on the others does not hold for them,
    /// so it is kept only when none is among the others.
    non_lipschitz: Vec<usize>,
    /// The full evaluation at the camera origin, shared by all camera rays.
    at_camera: Cache<R>,
}

impl<R: Scalar> CachedScene<R> {
    pub(crate) fn new(job: &Job) -> Self {
        let conv = job.settings.rotation_convention;
        let objects = job.scene.objects.iter().map(|o| Instance::skipping_identity(o.shape.clone(), o, conv)).collect();
        let non_lipschitz =
            job.scene.objects.iter().enumerate().filter(|(_, o)| !o.shape.is_lipschitz()).map(|(i, _)| i).collect();
        let mut scene = CachedScene { objects, non_lipschitz, at_camera: Cache::empty() };
        let mut cache = Cache::empty();
        scene.full(&mut cache, Vec3::of(job.scene.camera.position), R::of(0.0));
        scene.at_camera = cache;
        scene
    }

    /// Evaluates every object; refreshes the cache.
    #[inline]
    fn full(&self, cache: &mut Cache<R>, p: Vec3<R>, t: R) -> (R, usize) {
        let inf = R::of(f64::INFINITY);
        let (mut first, mut second, mut closest) = (inf, inf, usize::MAX);
        for (i, o) in self.objects.iter().enumerate() {
            let d = o.distance(p);
            if d < first {
                second = first;
                first = d;
                closest = i;
            } else if d < second {
                second = d;
            }
        }
        // The bound `second − |t − t_full|` on the other objects needs their
        // SDFs to be 1-Lipschitz; a Mandelbulb's estimate can fall faster
        // (found by tests/properties.rs: a box's distance returned where the
        // bulb's was smaller, and the march stopped 3.5e-5 further on).
        let valid = closest != usize::MAX && self.non_lipschitz.iter().all(|&i| i == closest);
        *cache = Cache { valid, closest, second, t_full: t };
        (first, closest)
    }
}

impl<R: Scalar> SceneDistance<R> for CachedScene<R> {
    type Scratch = Cache<R>;
    type Penumbra = Self;

    fn scratch(&self) -> Cache<R> {
        Cache::empty()
    }

    fn begin(&self, _rays: &Rays<R>, from_camera: bool, _reach: f64, cache: &mut Cache<R>) {
        *cache = if from_camera { self.at_camera } else { Cache::empty() };
    }

    #[inline]
    fn nearest(&self, at: &Probe<R>, cache: &mut Cache<R>) -> (R, R, u32) {
        let (p, t) = (at.p, at.t);
        let all = self.objects.len() as u32;
        let id = |i: usize| if i == usize::MAX { R::of(-1.0) } else { R::of(i as f64) };
        if cache.valid {
            let d = self.objects[cache.closest].distance(p);
            // Every other object is at least second − |t − t_full| away
            // (t falls back after an over-relaxed step that overshot).
            if d < cache.second - (t - cache.t_full).abs() {
                return (d, id(cache.closest), 1);
            }
            let (d, closest) = self.full(cache, p, t);
            return (d, id(closest), 1 + all);
        }
        let (d, closest) = self.full(cache, p, t);
        (d, id(closest), all)
    }

    fn object(&self, id: usize, p: Vec3<R>) -> R {
        self.objects[id].distance(p)
    }
}
