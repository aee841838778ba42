//! The `baseline` engine: deliberately straightforward, as in the SPHERE
//! paper. Every object sits behind a trait object and every step evaluates
//! every object. It stays forever as the correctness baseline and the
//! denominator of every speed-up.

use super::{Engine, Job, Precision, render_by_bands};
use crate::error::Result;
use crate::film::Film;
use crate::instance::Instance;
use crate::integrator::{Integrator, Probe, Rays, SceneDistance};
use crate::real::{Real, Scalar};
use crate::scene::Scene;
use crate::sdf::{Sdf, Shape};
use crate::settings::Settings;
use crate::stats::Counters;
use crate::vector::Vec3;

pub struct Baseline;

impl Engine for Baseline {
    fn name(&self) -> &'static str {
        "baseline"
    }

    fn summary(&self) -> &'static str {
        "trait objects, every object's distance at every step (the reference for speed-ups)"
    }

    fn render(&self, job: &Job, film: &mut Film) -> Result<Counters> {
        match job.precision {
            Precision::F64 => render_in::<super::F64>(job, film),
            Precision::F32 => render_in::<super::F32>(job, film),
        }
    }
}

/// The one integrator on packets of one ray, row by row.
fn render_in<R: Scalar>(job: &Job, film: &mut Film) -> Result<Counters> {
    let objects = ObjectList::<R>::new(job.scene, job.settings);
    let integrator = Integrator::new(job.scene, job.settings, job.specialize, objects);
    let width = job.settings.width as usize;
    render_by_bands(job, film, 1, |y0, out| integrator.band::<R>(y0, width, out))
}

/// One object's distance behind dynamic dispatch.
///
/// The point goes as three numbers, in registers, not as a `Vec3` behind a
/// pointer: in f32 the callee read the caller's three 4-byte stores with
/// one 8-byte load, which the CPU cannot forward from its store buffer
/// (docs/benchmarks.md, "One integrator for every engine").
trait ObjectSdf<R>: Send + Sync {
    fn distance(&self, x: R, y: R, z: R) -> R;
}

impl<R: Real, S: Sdf + Send + Sync> ObjectSdf<R> for Instance<S> {
    fn distance(&self, x: R, y: R, z: R) -> R {
        Instance::distance(self, Vec3::new(x, y, z))
    }
}

/// The scene as a list of trait objects.
pub(crate) struct ObjectList<R> {
    objects: Vec<Box<dyn ObjectSdf<R>>>,
}

impl<R: Real> ObjectList<R> {
    pub(crate) fn new(scene: &Scene, settings: &Settings) -> Self {
        let conv = settings.rotation_convention;
        let objects = scene
            .objects
            .iter()
            .map(|o| -> Box<dyn ObjectSdf<R>> {
                match &o.shape {
                    Shape::Sphere(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Plane(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Box(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Torus(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Cone(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Octahedron(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::BoxFrame(s) => Box::new(Instance::new(s.clone(), o, conv)),
                    Shape::Mandelbulb(s) => Box::new(Instance::new(s.clone(), o, conv)),
                }
            })
            .collect();
        ObjectList { objects }
    }
}

impl<R: Scalar> SceneDistance<R> for ObjectList<R> {
    /// The baseline remembers nothing between steps.
    type Scratch = ();
    type Penumbra = Self;

    fn scratch(&self) {}

    fn begin(&self, _rays: &Rays<R>, _from_camera: bool, _reach: f64, _scratch: &mut ()) {}

    fn nearest(&self, at: &Probe<R>, _scratch: &mut ()) -> (R, R, u32) {
        let p = at.p;
        let mut best = (R::of(f64::INFINITY), -1.0);
        for (i, o) in self.objects.iter().enumerate() {
            let d = o.distance(p.x, p.y, p.z);
            if d < best.0 {
                best = (d, i as f64);
            }
        }
        (best.0, R::of(best.1), self.objects.len() as u32)
    }

    fn object(&self, id: usize, p: Vec3<R>) -> R {
        self.objects[id].distance(p.x, p.y, p.z)
    }
}
