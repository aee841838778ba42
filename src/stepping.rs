//! How a march steps along its ray: the step rule of sphere tracing and the
//! mitigations of single-precision stalls, written once for every number
//! type (a scalar for the `baseline` and `algorithmic` engines, SIMD lanes
//! for `simd`, the flop counter for `--features flops`).
//!
//! A march asks [`Walk::point`] where to evaluate the scene, then hands the
//! distance found there to [`Walk::advance`], which decides per lane whether
//! that is a hit, moves the ray, and says whether the move stalled. Each
//! option of [`Stepping`] changes one thing, so that each mitigation of
//! `docs/precision.md` can be measured on its own.

use crate::real::Real;
use crate::sdf::Shape;
use crate::shading::Shadows;
use crate::vector::Vec3;

/// The step rule of a march. The named presets ([`Stepping::PRESETS`]) are
/// what `--stepping` selects; each differs from its neighbour in one field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stepping {
    /// Accumulate the position, `p += s·d`, as the SPHERE tracer did, rather
    /// than compute it from t as `o + t·d`. Its rounding errors add up, and
    /// a step stalls as soon as `p + s·d` rounds back to p.
    pub accumulate: bool,
    /// The hit epsilon at t is at least the spacing of floats there (of the
    /// render's precision, `2 · u · t`), so that a step that is not a hit
    /// always moves its ray: no stall. Off, the epsilon is absolute.
    pub epsilon_floor: bool,
    /// Every step that is not a hit is at least `min_step · 2u · t` long
    /// (0: off): it moves the ray, but can step past a surface by that much.
    pub min_step: f64,
    /// Over-relaxation ω (Keinert et al. 2014, "Enhanced sphere tracing"):
    /// steps of ω·d, 1 ≤ ω < 2, checked at the next point (the unbounding
    /// spheres of two points must overlap); where they do not, the march
    /// goes back to the plain step and stays at ω = 1. 1: plain sphere
    /// tracing.
    pub relaxation: f64,
}

impl Default for Stepping {
    fn default() -> Self {
        Stepping::FLOOR
    }
}

impl Stepping {
    /// The SPHERE tracer's rule: accumulated position, absolute epsilon.
    pub const NAIVE: Stepping = Stepping { accumulate: true, ..Stepping::PLAIN };
    /// Position from t, absolute epsilon.
    pub const PLAIN: Stepping = Stepping { accumulate: false, epsilon_floor: false, min_step: 0.0, relaxation: 1.0 };
    /// Position from t, epsilon at least the spacing of floats: the default.
    pub const FLOOR: Stepping = Stepping { epsilon_floor: true, ..Stepping::PLAIN };
    /// Position from t, absolute epsilon, steps of at least 4 · 2u · t.
    pub const MIN_STEP: Stepping = Stepping { min_step: 4.0, ..Stepping::PLAIN };
    /// The default with over-relaxed steps, ω = 1.6 (Keinert et al.'s value).
    pub const RELAXED: Stepping = Stepping { relaxation: 1.6, ..Stepping::FLOOR };

    pub const PRESETS: [(&'static str, Stepping); 5] = [
        ("naive", Stepping::NAIVE),
        ("plain", Stepping::PLAIN),
        ("floor", Stepping::FLOOR),
        ("min-step", Stepping::MIN_STEP),
        ("relaxed", Stepping::RELAXED),
    ];

    pub fn from_name(name: &str) -> Option<Stepping> {
        Stepping::PRESETS.iter().find(|(n, _)| *n == name).map(|&(_, s)| s)
    }

    /// The preset's name, or a description of a combination that is none.
    pub fn name(&self) -> String {
        match Stepping::PRESETS.iter().find(|(_, s)| s == self) {
            Some((n, _)) => (*n).to_string(),
            None => format!(
                "{}{}{}{}",
                if self.accumulate { "accumulated p" } else { "p from t" },
                if self.epsilon_floor { ", epsilon floor" } else { ", absolute epsilon" },
                if self.min_step > 0.0 { format!(", min step {}·2u·t", self.min_step) } else { String::new() },
                if self.relaxation > 1.0 { format!(", relaxation {}", self.relaxation) } else { String::new() },
            ),
        }
    }

    /// Checks the combination: ω in [1, 2), a finite non-negative minimum
    /// step, and no relaxation with an accumulated position (going back to
    /// the plain step needs the position of the last point).
    pub fn check(&self) -> Result<(), String> {
        if !(self.relaxation >= 1.0 && self.relaxation < 2.0) {
            return Err(format!("relaxation must be in [1, 2), got {}", self.relaxation));
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return Err(format!("minimum step must be >= 0, got {}", self.min_step));
        }
        if self.accumulate && self.relaxation > 1.0 {
            return Err("over-relaxation needs the position from t, not accumulated (`naive`)".into());
        }
        Ok(())
    }

    /// The rule the marches of a scene of `shapes` use. Over-relaxation
    /// relies on the scene distance being a 1-Lipschitz bound
    /// ([`Shape::is_lipschitz`]), and the Mandelbulb's estimator is not
    /// one: relaxed, `scenes/mandelbulb.json` (64x36, f64) moved 2.5% of its
    /// values by more than 1/255, as the march stopped at other points of
    /// the fractal. Scenes with such a shape step plain (ω = 1).
    pub fn for_shapes<'s>(self, mut shapes: impl Iterator<Item = &'s Shape>) -> Stepping {
        if shapes.any(|s| !s.is_lipschitz()) { Stepping { relaxation: 1.0, ..self } } else { self }
    }

    /// The rule of shadow rays. A soft shadow's penumbra is the least
    /// k·d/t over the points the ray steps to, and relaxed steps visit
    /// fewer of them (`scenes/soft_shadows.json` moved 4.7% of its values by
    /// more than 1/255): soft shadow rays step plain.
    pub fn for_shadows(self, shadows: Shadows) -> Stepping {
        if matches!(shadows, Shadows::Soft { .. }) { Stepping { relaxation: 1.0, ..self } } else { self }
    }

    /// The slope in t of the hit epsilon's floor for a number type of unit
    /// roundoff `u` (`Real::UNIT_ROUNDOFF`): the epsilon at t is
    /// `max(epsilon, slope · t)`, with slope `2u` (the spacing of floats at
    /// t is at most `2u · t`), or 0 without the floor.
    pub fn epsilon_floor_slope(&self, unit_roundoff: f64) -> f64 {
        if self.epsilon_floor { 2.0 * unit_roundoff } else { 0.0 }
    }
}

/// Shadow and reflection rays start this many hit epsilons off the surface,
/// along the normal, so that they do not hit it again at once.
pub const OFFSET_EPSILONS: f64 = 10.0;

/// With the epsilon floor, the normals' central differences step at least
/// this many unit roundoffs of the point's largest coordinate, so that the
/// points p ± h differ by far more than their rounding. Measured on the
/// showcase in f32 at epsilon 1e-7 (docs/precision.md): 49% of values within
/// 1/255 of f64 with h = epsilon, 98.4% with 64. Larger is not better: 256
/// brought the octahedron in too, but at the default epsilon it moved the
/// Mandelbulb's normals (a fractal's gradient depends on h) and the image
/// fell from 99.87% to 99.17%. With 64, h exceeds the default epsilon only
/// beyond |p| = 26 (f32), and no image of `scenes/` changes.
pub const NORMAL_ULPS: f64 = 64.0;

/// With the epsilon floor, secondary rays start at least this many unit
/// roundoffs of the hit point's largest coordinate (times
/// [`OFFSET_EPSILONS`]) off the surface, clear of the rounding of the hit
/// point and of the SDF there. (1, 4 and 16 measured within 0.1% of each
/// other at epsilon 1e-7.)
pub const OFFSET_ULPS: f64 = 4.0;

/// A [`Stepping`] and epsilon converted once to the number type of a march.
#[derive(Clone, Copy)]
pub struct Stepper<R> {
    eps: R,
    floor: R,
    /// `NORMAL_ULPS · u` and `OFFSET_ULPS · u` with the floor, else 0.
    normal_floor: R,
    offset_floor: R,
    min_step: R,
    omega: R,
    accumulate: bool,
    relax: bool,
    min: bool,
}

impl<R: Real> Stepper<R> {
    /// (Inlined: the packet kernels build one per march, and a call out of
    /// a kernel runs without its vector instructions.)
    #[inline(always)]
    pub fn new(stepping: &Stepping, epsilon: f64) -> Self {
        Stepper {
            eps: R::of(epsilon),
            floor: R::of(stepping.epsilon_floor_slope(R::UNIT_ROUNDOFF)),
            normal_floor: R::of(if stepping.epsilon_floor { NORMAL_ULPS * R::UNIT_ROUNDOFF } else { 0.0 }),
            offset_floor: R::of(if stepping.epsilon_floor { OFFSET_ULPS * R::UNIT_ROUNDOFF } else { 0.0 }),
            min_step: R::of(stepping.min_step * 2.0 * R::UNIT_ROUNDOFF),
            omega: R::of(stepping.relaxation),
            accumulate: stepping.accumulate,
            relax: stepping.relaxation > 1.0,
            min: stepping.min_step > 0.0,
        }
    }

    /// A walk from the ray's origin `o`, at t = 0.
    #[inline(always)]
    pub fn start(&self, o: Vec3<R>) -> Walk<R> {
        let zero = R::of(0.0);
        Walk { t: zero, p: o, omega: self.omega, last_t: zero, last_d: zero, last_step: zero }
    }

    /// The hit epsilon at `t`: with the epsilon floor at least the spacing
    /// of floats at t, so that a step that is not a hit moves the ray (it
    /// is longer than half that spacing).
    #[inline(always)]
    pub fn epsilon_at(&self, t: R) -> R {
        self.eps.max(self.floor * t)
    }

    /// The step h of the normals' central differences at `p`: epsilon, and
    /// with the floor at least [`NORMAL_ULPS`] roundoffs of |p|.
    #[inline(always)]
    pub fn normal_step(&self, p: Vec3<R>) -> R {
        self.eps.max(self.normal_floor * p.abs().max_element())
    }

    /// The gradient of `f` at `p` by central differences of step
    /// [`Stepper::normal_step`], each divided by the span its two points
    /// really have. `p ± h` rounds to the floats nearest it, and at |p| far
    /// above h that moves each end by up to half the spacing of floats
    /// there: dividing all three by the nominal 2h turned those roundings
    /// into a tilt of the normal (0.3% in f32 on bench96, where |p| ≈ 30).
    /// The span `(p + h) − (p − h)` is computed exactly where |p| is well
    /// above h (two floats within a factor of 2: Sterbenz), and to a
    /// relative roundoff elsewhere, so the quotient no longer carries the
    /// rounding of the points.
    #[inline(always)]
    pub fn gradient(&self, p: Vec3<R>, mut f: impl FnMut(Vec3<R>) -> R) -> Vec3<R> {
        let h = self.normal_step(p);
        let zero = R::of(0.0);
        let (dx, dy, dz) = (Vec3::new(h, zero, zero), Vec3::new(zero, h, zero), Vec3::new(zero, zero, h));
        // A loop, not six calls: a caller's SDFs then inline once here, not
        // six times (compile time of the SIMD kernels).
        let points = [p + dx, p - dx, p + dy, p - dy, p + dz, p - dz];
        let mut v = [zero; 6];
        for (v, q) in v.iter_mut().zip(points) {
            *v = f(q);
        }
        let (sx, sy, sz) = (points[0].x - points[1].x, points[2].y - points[3].y, points[4].z - points[5].z);
        Vec3::new((v[0] - v[1]) / sx, (v[2] - v[3]) / sy, (v[4] - v[5]) / sz)
    }

    /// How far off the surface at `p` a secondary ray starts:
    /// [`OFFSET_EPSILONS`] epsilons, and with the floor at least as many
    /// times [`OFFSET_ULPS`] roundoffs of |p|.
    #[inline(always)]
    pub fn offset(&self, p: Vec3<R>) -> R {
        self.eps.max(self.offset_floor * p.abs().max_element()) * R::of(OFFSET_EPSILONS)
    }
}

/// One ray's (or one packet's, lane by lane) progress along its march.
#[derive(Clone, Copy)]
pub struct Walk<R> {
    /// Distance along the ray.
    pub t: R,
    /// The accumulated position (only with [`Stepping::accumulate`]).
    p: Vec3<R>,
    /// The relaxation still in force (1 after a failed relaxed step).
    omega: R,
    /// The last accepted point: its t, the distance there and the step
    /// taken from it (relaxation only).
    last_t: R,
    last_d: R,
    last_step: R,
}

/// What one step did, per lane.
pub struct Step<M> {
    /// The distance is below the hit epsilon: the march ends here.
    pub hit: M,
    /// A relaxed step had overshot: this point is dropped and the ray went
    /// back to the plain step from the last point.
    pub back: M,
    /// The ray should have moved and did not.
    pub stalled: M,
}

impl<R: Real> Walk<R> {
    /// Where to evaluate the scene distance.
    #[inline(always)]
    pub fn point(&self, stepper: &Stepper<R>, o: Vec3<R>, d: Vec3<R>) -> Vec3<R> {
        if stepper.accumulate { self.p } else { o + d * self.t }
    }

    /// Takes the step for scene distance `dist` at the current point, on
    /// the `active` lanes. `limit` is where the march ends (its maximum
    /// distance, or the light of a shadow ray): a relaxed step that would
    /// reach it is taken plain, so that no surface before it is skipped.
    #[inline(always)]
    pub fn advance(&mut self, stepper: &Stepper<R>, d: Vec3<R>, dist: R, limit: R, active: R::Mask) -> Step<R::Mask> {
        let t = self.t;
        let none = active & !active;
        // The two points' unbounding spheres do not overlap (a negative
        // distance, inside an object, never does): a surface may lie
        // between them.
        let back = if stepper.relax {
            active & self.omega.gt(R::of(1.0)) & (dist + self.last_d).lt(self.last_step)
        } else {
            none
        };
        let hit = active & !back & dist.lt(stepper.epsilon_at(t));
        let moving = active & !hit & !back;
        let mut s = dist;
        if stepper.relax {
            let relaxed = dist * self.omega;
            s = R::select((t + relaxed).ge(limit), dist, relaxed);
            self.last_t = R::select(moving, t, self.last_t);
            self.last_d = R::select(moving, dist, self.last_d);
            self.last_step = R::select(moving, s, self.last_step);
            self.omega = R::select(back, R::of(1.0), self.omega);
        }
        if stepper.min {
            s = s.max(stepper.min_step * t);
        }
        let next = t + s;
        let stalled = if stepper.accumulate {
            let q = self.p + d * s;
            let still = q.x.le(self.p.x) & q.x.ge(self.p.x);
            let still = still & q.y.le(self.p.y) & q.y.ge(self.p.y);
            let still = still & q.z.le(self.p.z) & q.z.ge(self.p.z);
            self.p = Vec3::select(moving, q, self.p);
            moving & still
        } else {
            moving & next.le(t)
        };
        let behind = self.last_t + self.last_d;
        self.t = R::select(moving, next, R::select(back, behind, t));
        Step { hit, back, stalled }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(stepping: Stepping, sdf: impl Fn(f64) -> f64, limit: f64) -> (f64, u32, u32) {
        let st = Stepper::<f64>::new(&stepping, 1e-4);
        let (o, d) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0));
        let mut w = st.start(o);
        let (mut steps, mut backs) = (0, 0);
        while w.t <= limit && steps < 1000 {
            let p = w.point(&st, o, d);
            steps += 1;
            let s = w.advance(&st, d, sdf(p.x), limit, true);
            backs += s.back as u32;
            if s.hit {
                return (w.t, steps, backs);
            }
        }
        (f64::INFINITY, steps, backs)
    }

    #[test]
    fn every_preset_finds_a_wall_and_relaxation_takes_fewer_steps() {
        // A wall at x = 10 seen along its normal, and a slab [5, 5.5]
        // that an over-relaxed step from afar would jump over.
        let wall = |x: f64| 10.0 - x;
        for (name, s) in Stepping::PRESETS {
            let (t, _, _) = walk(s, wall, 100.0);
            assert!((t - 10.0).abs() < 1e-3, "{name}: {t}");
        }
        // A ray parallel to a floor 1 below it, towards a wall at 20: plain
        // steps are 1 long, relaxed ones 1.6 until the wall is near (where
        // one overlap check fails, conservatively, and ω drops to 1).
        let grazing = |x: f64| (1.0f64).min(20.0 - x);
        for (name, s) in Stepping::PRESETS {
            let (t, _, _) = walk(s, grazing, 100.0);
            assert!((t - 20.0).abs() < 1e-3, "{name}, grazing: {t}");
        }
        let (_, plain, _) = walk(Stepping::FLOOR, grazing, 100.0);
        let (t, relaxed, backs) = walk(Stepping::RELAXED, grazing, 100.0);
        assert!((t - 20.0).abs() < 1e-3 && backs == 1, "relaxed: hit at {t}, {backs} steps back");
        assert!(relaxed < plain, "relaxed {relaxed} steps, plain {plain}");
    }

    #[test]
    fn a_relaxed_step_past_a_thin_slab_goes_back() {
        // Distance to the slab [4, 4.01] from a point at x: from x = 0 a
        // step of 1.6·4 lands past it; the spheres do not overlap, the walk
        // goes back and hits the slab's near face.
        let slab = |x: f64| (4.0 - x).max(x - 4.01);
        // Back to the plain step from the last point (t = 0 + 4), which
        // lands on the slab: 3 steps.
        let (t, steps, backs) = walk(Stepping::RELAXED, slab, 100.0);
        assert!((t - 4.0).abs() < 1e-3, "hit at {t}");
        assert_eq!((backs, steps), (1, 3));
    }

    #[test]
    fn a_relaxed_step_never_passes_the_limit_unchecked() {
        // A slab just before the limit: the relaxed step that would reach
        // the limit is taken plain.
        let slab = |x: f64| (9.0 - x).max(x - 9.01);
        let (t, _, _) = walk(Stepping::RELAXED, slab, 10.0);
        assert!((t - 9.0).abs() < 1e-3, "hit at {t}");
    }

    #[test]
    fn checks_reject_what_cannot_work() {
        assert!(Stepping { relaxation: 2.0, ..Stepping::FLOOR }.check().is_err());
        assert!(Stepping { relaxation: 1.5, ..Stepping::NAIVE }.check().is_err());
        assert!(Stepping { min_step: f64::NAN, ..Stepping::PLAIN }.check().is_err());
        for (_, s) in Stepping::PRESETS {
            assert!(s.check().is_ok());
        }
        assert_eq!(Stepping::from_name("min-step"), Some(Stepping::MIN_STEP));
        assert_eq!(Stepping::default().name(), "floor");
        // A minimum step must be finite and at least 0.
        assert!(Stepping { min_step: -1.0, ..Stepping::PLAIN }.check().is_err());
        assert!(Stepping { min_step: f64::INFINITY, ..Stepping::PLAIN }.check().is_err());
    }

    /// The lengths a march takes from its rule: the hit epsilon, the
    /// normals' step and the secondary rays' offset are the epsilon, and
    /// with the floor at least so many roundoffs of t or of |p|; the
    /// gradient of a linear function is its slope in each axis.
    #[test]
    fn epsilons_grow_with_the_floor_and_gradients_divide_by_their_span() {
        let eps = 1e-4;
        let u = f32::EPSILON as f64 / 2.0;
        let floor = Stepper::<f32>::new(&Stepping::FLOOR, eps);
        let plain = Stepper::<f32>::new(&Stepping::PLAIN, eps);
        let far = Vec3::new(-1000.0f32, 20.0, 3.0);
        let near = Vec3::new(0.5f32, -0.25, 0.0);
        let close = |a: f32, b: f64| assert!((a as f64 - b).abs() <= 1e-6 * b, "{a} against {b}");
        close(floor.epsilon_at(1e4), 2.0 * u * 1e4);
        close(floor.epsilon_at(1.0), eps);
        close(plain.epsilon_at(1e4), eps);
        close(floor.normal_step(far), NORMAL_ULPS * u * 1000.0);
        close(floor.normal_step(near), eps);
        close(plain.normal_step(far), eps);
        close(floor.offset(far), OFFSET_ULPS * u * 1000.0 * OFFSET_EPSILONS);
        close(floor.offset(near), eps * OFFSET_EPSILONS);
        close(plain.offset(far), eps * OFFSET_EPSILONS);
        let stepper = Stepper::<f64>::new(&Stepping::FLOOR, eps);
        let g = stepper.gradient(Vec3::new(1.5, -2.0, 0.25), |q| 3.0 * q.x - 2.0 * q.y + 0.5 * q.z);
        for (got, slope) in [(g.x, 3.0), (g.y, -2.0), (g.z, 0.5)] {
            assert!((got - slope).abs() < 1e-9, "{got} against {slope}");
        }
    }

    /// A stall is a step that does not move the ray, and only such a step:
    /// with the accumulated position (`naive`) where p + s·d rounds back to
    /// p, with the position from t where t + s rounds to t (f32).
    #[test]
    fn a_stall_is_a_step_that_does_not_move() {
        let d = Vec3::new(1.0f32, 0.0, 0.0);
        let far = Vec3::new(1e4f32, 0.0, 0.0);
        let stalled = |stepping: Stepping, t: f32, dist: f32| {
            let stepper = Stepper::<f32>::new(&stepping, 1e-6);
            let mut w = stepper.start(far);
            w.t = t;
            w.advance(&stepper, d, dist, f32::INFINITY, true).stalled
        };
        assert!(stalled(Stepping::NAIVE, 0.0, 1e-4), "1e4 + 1e-4 rounds to 1e4");
        assert!(!stalled(Stepping::NAIVE, 0.0, 1.0));
        assert!(stalled(Stepping::PLAIN, 1e8, 1.0), "1e8 + 1 rounds to 1e8");
        assert!(!stalled(Stepping::PLAIN, 1e4, 1.0));
    }

    /// Each preset is the rule its name says (no two alike), and the rules
    /// of a scene with a shape that is not 1-Lipschitz and of soft shadow
    /// rays drop over-relaxation and nothing else.
    #[test]
    fn presets_are_what_they_are_named_and_scenes_drop_only_relaxation() {
        for (name, s) in Stepping::PRESETS {
            assert_eq!((s.name(), Stepping::from_name(name)), (name.to_string(), Some(s)));
        }
        let u = f32::EPSILON as f64 / 2.0;
        assert_eq!((Stepping::FLOOR.epsilon_floor_slope(u), Stepping::PLAIN.epsilon_floor_slope(u)), (2.0 * u, 0.0));
        let ball = Shape::Sphere(crate::sdf::Sphere { radius: 1.0 });
        let bulb = Shape::Mandelbulb(crate::sdf::Mandelbulb { power: 8.0, iterations: 5, bailout: 2.0 });
        let relaxed = Stepping::RELAXED;
        assert_eq!(relaxed.for_shapes([&ball].into_iter()), relaxed);
        assert_eq!(relaxed.for_shapes([&ball, &bulb].into_iter()), Stepping::FLOOR);
        assert_eq!(relaxed.for_shadows(Shadows::Hard), relaxed);
        assert_eq!(relaxed.for_shadows(Shadows::Soft { k: 8.0 }), Stepping::FLOOR);
        assert_eq!(Stepping::MIN_STEP.for_shadows(Shadows::Soft { k: 8.0 }), Stepping::MIN_STEP);
    }
}
