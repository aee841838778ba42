//! What a packet's hits look like: their normals, the direct light at them
//! (ambient plus Phong for every light, with shadow rays), and the
//! reflections they spawn, followed to the scene's maximum depth.

use super::{Integrator, March, SceneDistance, Tally};
use crate::real::{Mask, Packet};
use crate::scene::Material;
use crate::shading;
use crate::simd::isa;
use crate::stepping::Stepper;
use crate::vector::Vec3;

/// The hit points of a packet: position, facing normal, incoming direction,
/// object id, and which lanes hit.
#[derive(Clone, Copy)]
struct Surface<L: Packet> {
    p: Vec3<L>,
    n: Vec3<L>,
    /// `p` lifted off the surface along `n` (the stepping rule's offset):
    /// where shadow and reflection rays start.
    lifted: Vec3<L>,
    d: Vec3<L>,
    id: L,
    hit: L::Mask,
}

impl<S> Integrator<'_, S> {
    /// Unit normals (facing the rays) of each hit lane's object at `p`, and
    /// the SDF evaluations they took: central differences of the object's
    /// SDF ([`Stepper::gradient`], 6 evaluations a lane), or a plane's own
    /// constant gradient (none).
    #[inline(never)]
    pub(super) fn normals<L: Packet>(&self, p: Vec3<L>, d: Vec3<L>, id: L, hit: L::Mask) -> (Vec3<L>, u64)
    where
        S: SceneDistance<L>,
    {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.normals_in(p, d, id, hit),
        )
    }

    #[inline(always)]
    fn normals_in<L: Packet>(&self, p: Vec3<L>, d: Vec3<L>, id: L, hit: L::Mask) -> (Vec3<L>, u64)
    where
        S: SceneDistance<L>,
    {
        let zero = L::of(0.0);
        let stepper = Stepper::<L>::new(&self.stepping, self.settings.epsilon);
        let mut g = Vec3::<L>::zero();
        let mut evals = 0;
        // Each distinct object among the lanes is evaluated once for all of
        // them; lanes keep the gradient of their own object.
        let mut todo = hit;
        while todo.any() {
            let lane = (0..L::LANES).find(|&i| L::mask_lane(todo, i)).expect("a lane is set");
            let obj = id.lane(lane) as usize;
            let mine = todo & id.ge(L::of(obj as f64)) & id.le(L::of(obj as f64));
            let grad = match self.gradients[obj] {
                Some(n) => Vec3::of(n),
                None => {
                    evals += 6 * L::count(mine);
                    stepper.gradient(
                        p,
                        #[inline(always)]
                        |q| self.distance.object(obj, q),
                    )
                }
            };
            g = Vec3::select(mine, grad, g);
            todo = todo & !mine;
        }
        let len = g.length();
        let ok = hit & len.gt(zero) & len.lt(L::of(f64::INFINITY));
        let n = Vec3::select(ok, g * (L::of(1.0) / L::select(ok, len, L::of(1.0))), Vec3::zero());
        (Vec3::select(n.dot(d).gt(zero), -n, n), evals)
    }

    /// Material values of each hit lane (zero elsewhere).
    #[inline(always)]
    fn gather<L: Packet>(&self, id: L, hit: L::Mask, f: impl Fn(&Material) -> f64) -> L {
        L::from_fn(|i| if L::mask_lane(hit, i) { f(&self.materials[id.lane(i) as usize]) } else { 0.0 })
    }

    /// Direct light at the hit lanes: ambient plus Phong for every light,
    /// each times its visibility.
    #[inline(always)]
    fn local<L: Packet>(&self, surface: &Surface<L>, tally: &mut Tally<L, S::Scratch>) -> Vec3<L>
    where
        S: SceneDistance<L>,
    {
        let Surface { p, n, lifted: q, d, id, hit } = *surface;
        let s = self.settings;
        let zero = L::of(0.0);
        let albedo = Vec3::new(
            self.gather(id, hit, |m| m.color.x),
            self.gather(id, hit, |m| m.color.y),
            self.gather(id, hit, |m| m.color.z),
        );
        let shininess = self.gather(id, hit, |m| m.shininess);
        let v = -d;
        let mut color = albedo * L::of(s.ambient);
        // Specialized, a zero specular term (and its power) is left out.
        let specular = (s.specular != 0.0 || !self.specialize).then(|| L::of(s.specular));
        // The same object for every light's shadow ray.
        let leaving = self.distance.leaving(id, hit, p);
        for &(light_pos, emission) in &self.lights {
            let to_light = Vec3::of(light_pos) - p;
            let r = to_light.length();
            let l = to_light * (L::of(1.0) / r);
            // Specialized, no shadow ray goes to a light behind the surface
            // (its response is zero). (A light exactly at p has no
            // direction; `n·l > 0` is false for its NaN.)
            let lit = if self.specialize { hit & n.dot(l).gt(zero) } else { hit };
            if !lit.any() {
                continue;
            }
            let to_light_q = Vec3::of(light_pos) - q;
            let dist_q = to_light_q.length();
            let vis = self.visibility(q, to_light_q * (L::of(1.0) / dist_q), dist_q, lit, leaving, tally);
            let lit = lit & vis.gt(zero);
            let response = shading::phong(n, l, v, albedo, specular, shininess);
            let add = Vec3::of(emission).mul_elem(response) * (shading::falloff(s.falloff, r) * vis);
            color = Vec3::select(lit, color + add, color);
        }
        color
    }

    /// Radiance along camera rays `d` from the camera origin, on the
    /// `active` lanes, and the first march with its normals (for the AOVs).
    ///
    /// Reflections are followed iteratively with a per-lane throughput:
    /// the radiance of a hit is its direct light times (1 − reflection)
    /// plus reflection times the radiance along the mirrored ray, the
    /// recursion of `docs/shading.md` unrolled, summed from the camera on.
    #[inline(always)]
    pub(super) fn radiance<L: Packet>(
        &self,
        d: Vec3<L>,
        active: L::Mask,
        tally: &mut Tally<L, S::Scratch>,
    ) -> (Vec3<L>, March<L>, Vec3<L>)
    where
        S: SceneDistance<L>,
    {
        let s = self.settings;
        let zero = L::of(0.0);
        let background = Vec3::<L>::of(s.background.into());
        let mut o = Vec3::<L>::of(self.camera.origin);
        let mut d = d;
        let mut active = active;
        let mut throughput = L::of(1.0);
        let mut total = Vec3::<L>::zero();
        let mut first: Option<(March<L>, Vec3<L>)> = None;
        // Camera rays leave no object.
        let mut leaving = L::of(-1.0);
        for depth in 0..=s.max_depth {
            let m = self.march(o, d, active, leaving, depth == 0, tally);
            let missed = active & !m.hit;
            total = Vec3::select(missed, total + background * throughput, total);
            let hit = m.hit;
            let p = o + d * m.t;
            let n = if hit.any() {
                let (n, evals) = self.normals(p, d, m.id, hit);
                tally.counters.sdf_evals += evals;
                n
            } else {
                Vec3::zero()
            };
            let keep = first.is_none();
            if hit.any() {
                let lifted = p + n * Stepper::<L>::new(&self.stepping, s.epsilon).offset(p);
                let local = self.local(&Surface { p, n, lifted, d, id: m.id, hit }, tally);
                let reflection = self.gather(m.id, hit, |mat| mat.reflection);
                total = Vec3::select(hit, total + local * (throughput * (L::of(1.0) - reflection)), total);
                throughput *= reflection;
                // Specialized, only reflective surfaces spawn reflection rays
                // (the others' would be weighted by zero).
                let reflects = if self.specialize { hit & reflection.gt(zero) } else { hit };
                active = if depth < s.max_depth { reflects } else { L::mask_from_fn(|_| false) };
                tally.counters.reflection_rays += L::count(active);
                o = lifted;
                d = d.reflect(n);
                leaving = self.distance.leaving(m.id, hit, p);
            } else {
                active = L::mask_from_fn(|_| false);
            }
            if keep {
                first = Some((m, n));
            }
            if !active.any() {
                break;
            }
        }
        let (m, n) = first.expect("the first march always runs");
        (total, m, n)
    }
}
