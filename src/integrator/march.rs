//! The marches of the integrator: camera and reflection rays, which stop
//! at the first surface, and shadow rays, which find how much of a light
//! arrives. Both are one loop, [`Integrator::walk`], that steps by the rule
//! of [`crate::stepping`] and asks the engine's [`SceneDistance`] for the
//! distance; what each kind of ray does with a step is a [`Visit`].
//!
//! The loop is compiled once per packet type and kind of ray through
//! [`isa::vectorized`], so that it runs with the vector instructions its
//! lanes were made for (and is not inlined into one huge band function,
//! which costs LLVM far more time than the parts do).

use super::{Integrator, March, Probe, Rays, SceneDistance, Tally};
use crate::real::{Mask, Packet};
use crate::shading::Shadows;
use crate::simd::isa;
use crate::stats::RayKind;
use crate::stepping::{Step, Stepper, Stepping};
use crate::vector::Vec3;

/// One march: its rays, the object they leave (−1: none; see
/// [`SceneDistance::leaving`]), whether they start at the camera, how far
/// beyond their segments they need the scene (see
/// [`SceneDistance::begin`]), and their step rule.
#[derive(Clone, Copy)]
struct Segment<'s, L: Packet> {
    rays: Rays<L>,
    leaving: L,
    from_camera: bool,
    reach: f64,
    stepping: &'s Stepping,
    kind: RayKind,
}

/// What a kind of ray does along its march.
trait Visit<L: Packet> {
    /// The lanes whose march goes on at `t` (besides those that hit).
    fn within(&self, t: L) -> L::Mask;
    /// Takes one step: the distance `dist` and nearest object found at `t`,
    /// and the lanes `active` after it (those that hit are off).
    fn step(&mut self, step: &Step<L::Mask>, dist: L, nearest: L, t: L, active: L::Mask);
}

/// Camera and reflection rays: the first hit, up to the maximum distance.
struct FirstHit<L: Packet> {
    max_t: L,
    id: L,
    hit: L::Mask,
}

impl<L: Packet> Visit<L> for FirstHit<L> {
    #[inline(always)]
    fn within(&self, t: L) -> L::Mask {
        !t.gt(self.max_t)
    }

    #[inline(always)]
    fn step(&mut self, step: &Step<L::Mask>, _dist: L, nearest: L, _t: L, _active: L::Mask) {
        self.hit = self.hit | step.hit;
        self.id = L::select(step.hit, nearest, self.id);
    }
}

/// Shadow rays: 0 where they hit before the light, and with soft shadows
/// Íñigo Quílez's penumbra, the least k·d/t over the points stepped to
/// (past the start).
struct Light<L: Packet> {
    dist: L,
    k: Option<L>,
    vis: L,
}

impl<L: Packet> Visit<L> for Light<L> {
    #[inline(always)]
    fn within(&self, t: L) -> L::Mask {
        t.lt(self.dist)
    }

    #[inline(always)]
    fn step(&mut self, step: &Step<L::Mask>, dist: L, _nearest: L, t: L, active: L::Mask) {
        let (zero, one) = (L::of(0.0), L::of(1.0));
        self.vis = L::select(step.hit, zero, self.vis);
        if let Some(k) = self.k {
            let penumbra = active & !step.back & t.gt(zero);
            self.vis = L::select(penumbra, self.vis.min(k * dist / L::select(penumbra, t, one)), self.vis);
        }
    }
}

impl<S> Integrator<'_, S> {
    /// Sphere tracing (Hart 1996) of the active lanes from `o` along `d`:
    /// from t = 0, step by the scene distance (by the rule of
    /// [`Settings::stepping`](crate::settings::Settings::stepping)) until it
    /// falls below epsilon, t exceeds the maximum distance, or the step
    /// budget runs out. `tally.steps` counts each lane's steps.
    #[inline(always)]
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
        let max_t = L::of(self.settings.max_distance);
        let rays = Rays { o, d, t_max: max_t, active };
        let kind = if from_camera { RayKind::Camera } else { RayKind::Reflection };
        let segment = Segment { rays, leaving, from_camera, reach: 0.0, stepping: &self.stepping, kind };
        let mut first = FirstHit { max_t, id: L::of(-1.0), hit: L::mask_from_fn(|_| false) };
        let (t, at_limit) = self.walk(&self.distance, &segment, &mut first, tally);
        March { t, id: first.id, hit: first.hit, at_limit }
    }

    /// How much of a light at distance `dist` along unit `l` from `q`
    /// arrives, per active lane (1 = all): 0 where the shadow ray hits
    /// something, and with soft shadows the penumbra of [`Light`].
    #[inline(always)]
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
        let k = match self.settings.shadows {
            Shadows::None => return L::of(1.0),
            Shadows::Hard => None,
            Shadows::Soft { k } => Some(k),
        };
        tally.counters.shadow_rays += L::count(active);
        // A soft shadow darkens by k·d/t wherever an object passes within
        // d < t/k of the ray, hit or not: every object within dist/k of the
        // segment counts.
        let reach = match k {
            Some(k) => (0..L::LANES).filter(|&i| L::mask_lane(active, i)).map(|i| dist.lane(i)).fold(0.0, f64::max) / k,
            None => 0.0,
        };
        let rays = Rays { o: q, d: l, t_max: dist, active };
        let segment = Segment {
            rays,
            leaving,
            from_camera: false,
            reach,
            stepping: &self.shadow_stepping,
            kind: RayKind::Shadow,
        };
        let mut light = Light { dist, k: k.map(L::of), vis: L::of(1.0) };
        if k.is_some() {
            self.soft_walk(&segment, &mut light, tally);
        } else {
            self.walk(&self.distance, &segment, &mut light, tally);
        }
        light.vis
    }

    /// The march of soft shadow rays, with the engine's
    /// [`penumbra`](SceneDistance::begin_penumbra) distance where it has one.
    /// Out of line: inlined into the shading beside the hard shadows' march,
    /// the choice (and its count of candidates) made course scene0's hard
    /// shadows 4-5% slower (`tools/ab_process.py`, 9 rounds).
    #[inline(never)]
    fn soft_walk<L: Packet>(&self, seg: &Segment<L>, light: &mut Light<L>, tally: &mut Tally<L, S::Scratch>)
    where
        S: SceneDistance<L>,
    {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || match self.distance.begin_penumbra(&seg.rays, seg.reach, tally.scratch) {
                Some(exact) => self.walk(&Begun(&exact), seg, light, tally),
                None => self.walk(&Begun(&self.distance), seg, light, tally),
            },
        );
    }

    /// The one march loop: steps the segment's rays by its rule, with the
    /// distances of `scene` (the engine's, or its [`penumbra`](SceneDistance::penumbra)
    /// one), until each lane hits, leaves `visit`'s range or runs out of
    /// steps, and returns where each lane stopped and which ran out of steps.
    #[inline(never)]
    fn walk<L: Packet, V: Visit<L>, D: SceneDistance<L, Scratch = S::Scratch>>(
        &self,
        scene: &D,
        seg: &Segment<L>,
        visit: &mut V,
        tally: &mut Tally<L, S::Scratch>,
    ) -> (L, L::Mask)
    where
        S: SceneDistance<L>,
    {
        // The body runs inside `isa::vectorized`, compiled with the packet's
        // instruction set.
        isa::vectorized::<L, _>(
            #[inline(always)]
            || {
                let Segment { rays, leaving, from_camera, reach, stepping, kind } = *seg;
                let Rays { o, d, t_max, mut active } = rays;
                let st = Stepper::<L>::new(stepping, self.settings.epsilon);
                let (zero, one) = (L::of(0.0), L::of(1.0));
                let scratch = &mut *tally.scratch;
                scene.begin(&rays, from_camera, reach, scratch);
                let mut evals = zero;
                // The lanes' steps before this march (tally.steps is summed per
                // pixel), so that this march's are the difference.
                let before = tally.steps;
                let mut packet_steps = 0u64;
                let started = L::count(active);
                let mut walk = st.start(o);
                let mut t = zero;
                for _ in 0..self.settings.max_steps {
                    active = active & visit.within(t);
                    if !active.any() {
                        break;
                    }
                    let at = Probe { p: walk.point(&st, o, d), dir: d, t, active, leaving };
                    let (dist, nearest, n) = scene.nearest(&at, scratch);
                    tally.steps += L::select(active, one, zero);
                    packet_steps += 1;
                    evals += L::select(active, L::of(n as f64), zero);
                    let step = walk.advance(&st, d, dist, t_max, active);
                    active = active & !step.hit;
                    visit.step(&step, dist, nearest, t, active);
                    tally.stalls += L::select(step.stalled, one, zero);
                    if step.back.any() {
                        scene.rewind(scratch);
                    }
                    t = walk.t;
                }
                // A lane whose last step took it past its range is done, not out of
                // steps.
                active = active & visit.within(t);
                tally.counters.sdf_evals += evals.sum() as u64;
                let occupancy = &mut tally.counters.occupancy[kind as usize];
                occupancy.marches += 1;
                occupancy.lanes += L::LANES as u64;
                occupancy.started += started;
                occupancy.steps += (tally.steps - before).sum() as u64;
                occupancy.lane_slots += packet_steps * L::LANES as u64;
                tally.counters.rays_at_step_limit += L::count(active);
                (t, active)
            },
        )
    }
}

/// A scene distance whose march has begun (on the scratch it is given):
/// the same distances, and nothing to do at the start.
struct Begun<'d, D>(&'d D);

impl<L: Packet, D: SceneDistance<L>> SceneDistance<L> for Begun<'_, D> {
    type Scratch = D::Scratch;
    type Penumbra = D::Penumbra;

    fn scratch(&self) -> D::Scratch {
        self.0.scratch()
    }

    fn give_back(&self, scratch: D::Scratch) {
        self.0.give_back(scratch);
    }

    #[inline(always)]
    fn begin(&self, _rays: &Rays<L>, _from_camera: bool, _reach: f64, _scratch: &mut D::Scratch) {}

    #[inline(always)]
    fn nearest(&self, at: &Probe<L>, scratch: &mut D::Scratch) -> (L, L, u32) {
        self.0.nearest(at, scratch)
    }

    #[inline(always)]
    fn rewind(&self, scratch: &mut D::Scratch) {
        self.0.rewind(scratch);
    }

    #[inline(always)]
    fn object(&self, id: usize, p: Vec3<L>) -> L {
        self.0.object(id, p)
    }

    #[inline(always)]
    fn leaving(&self, id: L, hit: L::Mask, p: Vec3<L>) -> L {
        self.0.leaving(id, hit, p)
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
        type Penumbra = Self;
        fn scratch(&self) {}
        fn begin(&self, _: &Rays<f64>, _: bool, _: f64, _: &mut ()) {}
        fn nearest(&self, _: &Probe<f64>, _: &mut ()) -> (f64, f64, u32) {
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
