//! The scalar integrator: sphere tracing, shadows, reflections and the
//! per-pixel sample loop, for any [`SceneSdf`] and any [`Scalar`] type.
//!
//! This is the control flow of `docs/shading.md`; the formulas themselves
//! live in `shading.rs` and the SDFs in `sdf/`. Engines that differ only in
//! how they evaluate the scene distance share all of this.

use crate::camera::Camera;
use crate::film::Pixel;
use crate::instance::Instance;
use crate::real::{Real, Scalar};
use crate::scene::{Material, Scene};
use crate::settings::{Settings, Shadows};
use crate::shading;
use crate::stats::Counters;
use crate::stepping::Stepper;
use crate::vector::Vec3;

/// The distance to a whole scene, as an engine chooses to compute it.
pub trait SceneSdf<R: Real>: Sync {
    /// What the engine remembers along one ray between steps (for example
    /// the closest-object cache of the `algorithmic` engine).
    type Cursor: Copy;

    /// A fresh cursor for a ray; `from_camera` says the ray starts at the
    /// camera origin, which lets an engine reuse work done once per frame.
    fn start(&self, from_camera: bool) -> Self::Cursor;

    /// Distance to the nearest object at `p` = o + t·d and that object's
    /// index (`usize::MAX` and +inf for a scene with no objects). Counts its
    /// SDF evaluations in `counters`.
    fn nearest(&self, cursor: &mut Self::Cursor, p: Vec3<R>, t: R, counters: &mut Counters) -> (R, usize);

    /// Distance to object `id` alone.
    fn object(&self, id: usize, p: Vec3<R>) -> R;
}

pub use crate::stepping::OFFSET_EPSILONS;

/// How a march ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum March<R> {
    /// The scene distance fell below epsilon at distance `t` along the ray,
    /// nearest object `id`.
    Hit { t: R, id: usize },
    /// t passed the maximum distance.
    Miss,
    /// The step budget ran out.
    StepLimit,
}

pub struct Tracer<'a, R: Scalar, S> {
    sdf: &'a S,
    settings: &'a Settings,
    materials: Vec<Material>,
    lights: Vec<(Vec3<R>, Vec3<R>)>,
    camera: Camera,
    stepper: Stepper<R>,
    /// The stepper of shadow rays (see [`crate::stepping::Stepping::for_shadows`]).
    shadow_stepper: Stepper<R>,
    /// Per object, its gradient where that is constant (planes).
    gradients: Vec<Option<Vec3<R>>>,
}

impl<'a, R: Scalar, S: SceneSdf<R>> Tracer<'a, R, S> {
    pub fn new(scene: &Scene, settings: &'a Settings, sdf: &'a S) -> Self {
        let stepping = settings.stepping.for_scene(scene);
        Tracer {
            sdf,
            settings,
            materials: scene.objects.iter().map(|o| o.material.clone()).collect(),
            lights: scene.lights.iter().map(|l| (Vec3::of(l.position), Vec3::of(l.emission))).collect(),
            camera: Camera::new(&scene.camera, settings.rotation_convention, settings.width, settings.height),
            stepper: Stepper::new(&stepping, settings.epsilon),
            shadow_stepper: Stepper::new(&stepping.for_shadows(settings.shadows), settings.epsilon),
            gradients: scene
                .objects
                .iter()
                .map(|o| {
                    Instance::new(o.shape.clone(), o, settings.rotation_convention).constant_gradient().map(Vec3::of)
                })
                .collect(),
        }
    }

    /// Sphere tracing (Hart 1996): from t = 0, step by the scene distance
    /// (by the rule of [`Settings::stepping`]) until it falls below epsilon,
    /// t exceeds `max_t`, or the step budget runs out.
    pub fn march(&self, o: Vec3<R>, d: Vec3<R>, max_t: R, from_camera: bool, c: &mut Counters) -> March<R> {
        let mut cursor = self.sdf.start(from_camera);
        let st = &self.stepper;
        let mut walk = st.start(o);
        for _ in 0..self.settings.max_steps {
            let t = walk.t;
            let (dist, id) = self.sdf.nearest(&mut cursor, walk.point(st, o, d), t, c);
            c.steps += 1;
            let step = walk.advance(st, d, dist, max_t, true);
            if step.hit {
                return March::Hit { t, id };
            }
            c.stalls += step.stalled as u64;
            if walk.t > max_t {
                return March::Miss;
            }
        }
        c.rays_at_step_limit += 1;
        March::StepLimit
    }

    /// Unit outward normal of object `id` at `p`: central differences of its
    /// SDF ([`Stepper::gradient`]), or the plane's own normal.
    pub fn normal(&self, id: usize, p: Vec3<R>, c: &mut Counters) -> Vec3<R> {
        if let Some(n) = self.gradients[id] {
            return n;
        }
        c.sdf_evals += 6;
        let g = self.stepper.gradient(p, |q| self.sdf.object(id, q));
        let len = g.length();
        if len > R::of(0.0) && len.is_finite() { g * (R::of(1.0) / len) } else { Vec3::zero() }
    }

    /// How much of the light at distance `dist` along unit `l` from `q`
    /// arrives (1 = all).
    fn visibility(&self, q: Vec3<R>, l: Vec3<R>, dist: R, c: &mut Counters) -> R {
        let k = match self.settings.shadows {
            Shadows::None => return R::of(1.0),
            Shadows::Hard => None,
            Shadows::Soft { k } => Some(R::of(k)),
        };
        c.shadow_rays += 1;
        let mut cursor = self.sdf.start(false);
        let st = &self.shadow_stepper;
        let mut walk = st.start(q);
        let mut vis = R::of(1.0);
        for _ in 0..self.settings.max_steps {
            let t = walk.t;
            if t >= dist {
                return vis;
            }
            let (d, _) = self.sdf.nearest(&mut cursor, walk.point(st, q, l), t, c);
            c.steps += 1;
            let step = walk.advance(st, l, d, dist, true);
            if step.hit {
                return R::of(0.0);
            }
            c.stalls += step.stalled as u64;
            if let Some(k) = k
                && t > R::of(0.0)
                && !step.back
            {
                vis = vis.min(k * d / t);
            }
        }
        c.rays_at_step_limit += 1;
        vis
    }

    /// Radiance arriving at `o` from direction `d` (unit); `depth` counts
    /// the reflections so far.
    pub fn radiance(&self, o: Vec3<R>, d: Vec3<R>, depth: u32, c: &mut Counters) -> Vec3<R> {
        match self.march(o, d, R::of(self.settings.max_distance), false, c) {
            March::Hit { t, id } => {
                let p = o + d * t;
                let n = self.facing_normal(id, p, d, c);
                self.shade(p, n, d, id, depth, c)
            }
            March::Miss | March::StepLimit => Vec3::of(self.settings.background.into()),
        }
    }

    /// The normal at a hit, turned to face the incoming ray.
    fn facing_normal(&self, id: usize, p: Vec3<R>, d: Vec3<R>, c: &mut Counters) -> Vec3<R> {
        let n = self.normal(id, p, c);
        if n.dot(d) > R::of(0.0) { -n } else { n }
    }

    /// Radiance leaving hit point `p` (facing normal `n`) towards −`d`.
    fn shade(&self, p: Vec3<R>, n: Vec3<R>, d: Vec3<R>, id: usize, depth: u32, c: &mut Counters) -> Vec3<R> {
        let s = self.settings;
        let material = &self.materials[id];
        let albedo = Vec3::of(material.color);
        let v = -d;
        let q = p + n * self.stepper.offset(p);
        let mut color = albedo * R::of(s.ambient);
        for &(light_pos, emission) in &self.lights {
            let to_light = light_pos - p;
            let r = to_light.length();
            let l = to_light * (R::of(1.0) / r);
            // Behind the surface: no light, no shadow ray. (A light exactly
            // at p has no direction; `!(n·l > 0)` also skips its NaN.)
            if !n.dot(l).gt(R::of(0.0)) {
                continue;
            }
            let to_light_q = light_pos - q;
            let dist_q = to_light_q.length();
            let vis = self.visibility(q, to_light_q * (R::of(1.0) / dist_q), dist_q, c);
            if vis <= R::of(0.0) {
                continue;
            }
            let response = shading::phong(n, l, v, albedo, Some(R::of(s.specular)), R::of(material.shininess));
            color = color + emission.mul_elem(response) * (shading::falloff(s.falloff, r) * vis);
        }
        let reflection = R::of(material.reflection);
        let local = color * (R::of(1.0) - reflection);
        if material.reflection > 0.0 && depth < s.max_depth {
            c.reflection_rays += 1;
            local + self.radiance(q, d.reflect(n), depth + 1, c) * reflection
        } else {
            local
        }
    }

    /// Everything for pixel (x, y): spp × spp stratified camera samples
    /// averaged in linear radiance, and the AOVs of the ray through the
    /// pixel centre.
    pub fn pixel(&self, x: u32, y: u32, c: &mut Counters) -> Pixel {
        let n = self.settings.spp;
        let origin = Vec3::of(self.camera.origin);
        let max_t = R::of(self.settings.max_distance);
        let mut px = Counters::default();
        let mut sum = Vec3::<R>::zero();
        let mut out = Pixel::default();
        let mut at_limit = false;
        for b in 0..n {
            for a in 0..n {
                // Divided, not multiplied by 1/n: the middle sample of an odd
                // n then sits exactly at the pixel centre.
                let u = R::of(x as f64 + (a as f64 + 0.5) / n as f64);
                let v = R::of(y as f64 + (b as f64 + 0.5) / n as f64);
                let d = self.camera.direction(u, v);
                px.primary_rays += 1;
                let march = self.march(origin, d, max_t, true, &mut px);
                let centre = n % 2 == 1 && a == n / 2 && b == n / 2;
                match march {
                    March::Hit { t, id } => {
                        let p = origin + d * t;
                        let normal = self.facing_normal(id, p, d, &mut px);
                        if centre {
                            record_aovs(&mut out, id, t, normal);
                        }
                        sum = sum + self.shade(p, normal, d, id, 0, &mut px);
                    }
                    March::Miss => sum = sum + Vec3::of(self.settings.background.into()),
                    March::StepLimit => {
                        at_limit = true;
                        sum = sum + Vec3::of(self.settings.background.into());
                    }
                }
            }
        }
        if n.is_multiple_of(2) {
            // No sample sits at the centre: trace one more ray for the AOVs.
            let half = R::of(0.5);
            let d = self.camera.direction(R::of(x as f64) + half, R::of(y as f64) + half);
            px.primary_rays += 1;
            match self.march(origin, d, max_t, true, &mut px) {
                March::Hit { t, id } => {
                    let normal = self.facing_normal(id, origin + d * t, d, &mut px);
                    record_aovs(&mut out, id, t, normal);
                }
                March::StepLimit => at_limit = true,
                March::Miss => {}
            }
        }
        let mean = sum * R::of(1.0 / (n * n) as f64);
        out.rgb = [mean.x.to_f64() as f32, mean.y.to_f64() as f32, mean.z.to_f64() as f32];
        out.steps = px.steps as f32;
        out.stalls = px.stalls as f32;
        px.pixels_at_step_limit += at_limit as u64;
        *c += px;
        out
    }
}

/// Writes the centre ray's AOVs: depth, facing normal and object id.
fn record_aovs<R: Scalar>(out: &mut Pixel, id: usize, t: R, n: Vec3<R>) {
    out.depth = t.to_f64() as f32;
    out.normal = [n.x.to_f64() as f32, n.y.to_f64() as f32, n.z.to_f64() as f32];
    out.object_id = id as f32;
}
