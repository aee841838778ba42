//! The `baseline` engine: deliberately straightforward, as in the SPHERE
//! paper. Every object sits behind a trait object and every step evaluates
//! every object. It stays forever as the correctness baseline and the
//! denominator of every speed-up.

use super::{Engine, Job, Precision, render_rows};
use crate::film::Image;
use crate::instance::Instance;
use crate::integrator::{SceneSdf, Tracer};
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

    fn render(&self, job: &Job) -> (Image, Counters) {
        match job.precision {
            Precision::F64 => render_in::<super::F64>(job),
            Precision::F32 => render_in::<super::F32>(job),
        }
    }
}

fn render_in<R: Scalar>(job: &Job) -> (Image, Counters) {
    let objects = ObjectList::<R>::new(job.scene, job.settings);
    let tracer = Tracer::new(job.scene, job.settings, &objects);
    render_rows(job, |x, y, c| tracer.pixel(x, y, c))
}

/// One object's distance behind dynamic dispatch.
trait ObjectSdf<R>: Send + Sync {
    fn distance(&self, p: Vec3<R>) -> R;
}

impl<R: Real, S: Sdf + Send + Sync> ObjectSdf<R> for Instance<S> {
    fn distance(&self, p: Vec3<R>) -> R {
        Instance::distance(self, p)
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

impl<R: Scalar> SceneSdf<R> for ObjectList<R> {
    /// The baseline remembers nothing between steps.
    type Cursor = ();

    fn start(&self, _from_camera: bool) {}

    fn nearest(&self, _cursor: &mut (), p: Vec3<R>, _t: R, c: &mut Counters) -> (R, usize) {
        let mut best = (R::of(f64::INFINITY), usize::MAX);
        for (i, o) in self.objects.iter().enumerate() {
            let d = o.distance(p);
            if d < best.0 {
                best = (d, i);
            }
        }
        c.sdf_evals += self.objects.len() as u64;
        best
    }

    fn object(&self, id: usize, p: Vec3<R>) -> R {
        self.objects[id].distance(p)
    }
}
