//! The two marches of the integrator: camera and reflection rays, which
//! stop at the first surface, and shadow rays, which find how much of a
//! light arrives.
//!
//! Both step by the rule of [`crate::stepping`] and ask the engine's
//! [`SceneDistance`] for the distance. Each is compiled once per packet
//! type through [`isa::vectorized`], so that it runs with the vector
//! instructions its lanes were made for (and is not inlined into one huge
//! band function, which costs LLVM far more time than the parts do).

use super::{Integrator, March, Rays, SceneDistance, Tally};
use crate::real::{Mask, Packet};
use crate::settings::Shadows;
use crate::simd::isa;
use crate::stepping::Stepper;
use crate::vector::Vec3;

impl<S> Integrator<'_, S> {
    /// Sphere tracing (Hart 1996) of the active lanes from `o` along `d`:
    /// from t = 0, step by the scene distance (by the rule of
    /// [`Settings::stepping`](crate::settings::Settings::stepping)) until it
    /// falls below epsilon, t exceeds the maximum distance, or the step
    /// budget runs out. `tally.steps` counts each lane's steps.
    #[inline(never)]
    pub(super) fn march<L: Packet>(
        &self,
        o: Vec3<L>,
        d: Vec3<L>,
        active: L::Mask,
        leaving: L,
        from_camera: bool,
        tally: &mut Tally<L, S::Scratch>,
    ) -> March<L>
    where
        S: SceneDistance<L>,
    {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.march_in(o, d, active, leaving, from_camera, tally),
        )
    }

    #[inline(always)]
    fn march_in<L: Packet>(
        &self,
        o: Vec3<L>,
        d: Vec3<L>,
        mut active: L::Mask,
        leaving: L,
        from_camera: bool,
        tally: &mut Tally<L, S::Scratch>,
    ) -> March<L>
    where
        S: SceneDistance<L>,
    {
        let st = Stepper::<L>::new(&self.stepping, self.settings.epsilon);
        let max_t = L::of(self.settings.max_distance);
        let (zero, one) = (L::of(0.0), L::of(1.0));
        let scene = &self.distance;
        let scratch = &mut *tally.scratch;
        scene.begin(&Rays { o, d, t_max: max_t, active }, from_camera, 0.0, scratch);
        let mut evals = zero;
        let mut walk = st.start(o);
        let mut t = zero;
        let mut id = L::of(-1.0);
        let mut hit = L::mask_from_fn(|_| false);
        for _ in 0..self.settings.max_steps {
            if !active.any() {
                break;
            }
            let (dist, nearest, n) = scene.nearest(walk.point(&st, o, d), d, t, active, leaving, scratch);
            tally.steps += L::select(active, one, zero);
            tally.counters.lane_slots += L::LANES as u64;
            evals += L::select(active, L::of(n as f64), zero);
            let step = walk.advance(&st, d, dist, max_t, active);
            hit = hit | step.hit;
            id = L::select(step.hit, nearest, id);
            active = active & !step.hit;
            tally.stalls += L::select(step.stalled, one, zero);
            if step.back.any() {
                scene.rewind(scratch);
            }
            t = walk.t;
            active = active & !t.gt(max_t);
        }
        tally.counters.sdf_evals += evals.sum() as u64;
        tally.counters.rays_at_step_limit += L::count(active);
        March { t, id, hit, at_limit: active }
    }

    /// How much of a light at distance `dist` along unit `l` from `q`
    /// arrives, per active lane (1 = all): 0 where the shadow ray hits
    /// something, and with soft shadows Íñigo Quílez's penumbra, the least
    /// k·d/t over the points the ray steps to.
    #[inline(never)]
    pub(super) fn visibility<L: Packet>(
        &self,
        q: Vec3<L>,
        l: Vec3<L>,
        dist: L,
        active: L::Mask,
        leaving: L,
        tally: &mut Tally<L, S::Scratch>,
    ) -> L
    where
        S: SceneDistance<L>,
    {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.visibility_in(q, l, dist, active, leaving, tally),
        )
    }

    #[inline(always)]
    fn visibility_in<L: Packet>(
        &self,
        q: Vec3<L>,
        l: Vec3<L>,
        dist: L,
        mut active: L::Mask,
        leaving: L,
        tally: &mut Tally<L, S::Scratch>,
    ) -> L
    where
        S: SceneDistance<L>,
    {
        let (zero, one) = (L::of(0.0), L::of(1.0));
        let k = match self.settings.shadows {
            Shadows::None => return one,
            Shadows::Hard => None,
            Shadows::Soft { k } => Some(k),
        };
        tally.counters.shadow_rays += L::count(active);
        let st = Stepper::<L>::new(&self.shadow_stepping, self.settings.epsilon);
        // A soft shadow darkens by k·d/t wherever an object passes within
        // d < t/k of the ray, hit or not: every object within dist/k of the
        // segment counts.
        let reach = match k {
            Some(k) => (0..L::LANES).filter(|&i| L::mask_lane(active, i)).map(|i| dist.lane(i)).fold(0.0, f64::max) / k,
            None => 0.0,
        };
        let k = k.map(L::of);
        let scene = &self.distance;
        let scratch = &mut *tally.scratch;
        scene.begin(&Rays { o: q, d: l, t_max: dist, active }, false, reach, scratch);
        let mut evals = zero;
        let mut walk = st.start(q);
        let mut t = zero;
        let mut vis = one;
        for _ in 0..self.settings.max_steps {
            active = active & t.lt(dist);
            if !active.any() {
                break;
            }
            let (d, _, n) = scene.nearest(walk.point(&st, q, l), l, t, active, leaving, scratch);
            tally.steps += L::select(active, one, zero);
            tally.counters.lane_slots += L::LANES as u64;
            evals += L::select(active, L::of(n as f64), zero);
            let step = walk.advance(&st, l, d, dist, active);
            vis = L::select(step.hit, zero, vis);
            active = active & !step.hit;
            if let Some(k) = k {
                let penumbra = active & !step.back & t.gt(zero);
                vis = L::select(penumbra, vis.min(k * d / L::select(penumbra, t, one)), vis);
            }
            tally.stalls += L::select(step.stalled, one, zero);
            if step.back.any() {
                scene.rewind(scratch);
            }
            t = walk.t;
        }
        tally.counters.sdf_evals += evals.sum() as u64;
        tally.counters.rays_at_step_limit += L::count(active);
        vis
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::settings::Settings;
    use crate::shading::Shadows;
    use crate::stats::Counters;

    /// A scene distance that is `h` everywhere: a plane parallel to every
    /// ray, `h` away from it.
    struct Parallel {
        h: f64,
    }

    impl SceneDistance<f64> for Parallel {
        type Scratch = ();
        fn scratch(&self) {}
        fn begin(&self, _: &Rays<f64>, _: bool, _: f64, _: &mut ()) {}
        fn nearest(&self, _: Vec3<f64>, _: Vec3<f64>, _: f64, _: bool, _: f64, _: &mut ()) -> (f64, f64, u32) {
            (self.h, 0.0, 1)
        }
        fn object(&self, _: usize, _: Vec3<f64>) -> f64 {
            self.h
        }
    }

    /// The visibility, shadow rays and steps of one shadow ray.
    fn visibility(shadows: Shadows, h: f64, dist: f64) -> (f64, u64, f64) {
        let scene = Scene::from_json(
            r#"{"camera": {"fov": 40, "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0}},
                "pointlight": {"position": {"x": 10, "y": 0, "z": 0}, "emission": {"x": 1, "y": 1, "z": 1}},
                "objects": [{"kind": "sphere", "position": {"x": 0, "y": 5, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0},
                  "reflection": 0, "shininess": 1, "color": {"x": 1, "y": 1, "z": 1}, "params": {"radius": 1}}]}"#,
            "parallel.json",
        )
        .unwrap();
        let settings = Settings { shadows, ..scene.settings.clone() };
        let integrator = Integrator::new(&scene, &settings, true, Parallel { h });
        let mut tally = Tally { steps: 0.0, stalls: 0.0, counters: Counters::default(), scratch: &mut () };
        let o = Vec3::new(0.0, 0.0, 0.0);
        let l = Vec3::new(1.0, 0.0, 0.0);
        let vis = integrator.visibility(o, l, dist, true, -1.0, &mut tally);
        (vis, tally.counters.shadow_rays, tally.steps)
    }

    /// Steps of 0.5 along a shadow ray 10 long, everything 0.5 away: the
    /// penumbra is the least k·d/t over the points stepped to past the
    /// start, t = 0.5, 1, …, 9.5, so k·0.5/9.5 (Quílez's estimate; the
    /// start, t = 0, is left out). Hard shadows see no hit: 1.
    #[test]
    fn the_penumbra_is_the_least_k_d_over_t() {
        let (soft, rays, steps) = visibility(Shadows::Soft { k: 4.0 }, 0.5, 10.0);
        assert_eq!(soft, 4.0 * 0.5 / 9.5);
        assert_eq!((rays, steps), (1, 20.0));
        let (wide, _, _) = visibility(Shadows::Soft { k: 40.0 }, 0.5, 10.0);
        assert_eq!(wide, 1.0, "k·d/t above 1 everywhere: no penumbra");
        let (hard, _, _) = visibility(Shadows::Hard, 0.5, 10.0);
        assert_eq!(hard, 1.0);
        // Nearer than epsilon at the start: a hit, no light.
        let (blocked, _, _) = visibility(Shadows::Soft { k: 4.0 }, 1e-6, 10.0);
        assert_eq!(blocked, 0.0);
    }
}
