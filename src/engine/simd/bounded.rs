//! Bounded culling (`--culling bounded`, the default): a step evaluates the
//! packet's candidates nearest entry first and stops at the first one no
//! lane's step can reach, and leaves out those its rays have left. Steps
//! are then bounded by what they can meet rather than by the distance to
//! everything: longer (never into an object), so marches take fewer.

use super::candidates::{Candidate, Candidates, NO_ENTRIES};
use super::exact::Exact;
use super::{Culler, Nearest, Prepared};
use crate::integrator::{Probe, Rays};
use crate::real::{Mask, Packet};
use crate::settings::{Settings, Shadows};
use crate::vector::Vec3;

/// What a plane's distance is scaled by, along a ray that does not near it:
/// any positive height becomes a length beyond every march (and +∞ where
/// it overflows, in f32), zero and negative heights stay hits.
const NEVER: f64 = 1e30;

/// Most candidates within a soft shadow's reach for which its rays evaluate
/// them all at every step; more, and they march with exact culling (see
/// [`Bounded::begin_penumbra`]).
const PENUMBRA_CANDIDATES: usize = 32;

/// The bounded-culling strategy over a prepared scene.
pub(crate) struct Bounded<'p> {
    scene: &'p Prepared,
    /// Whether steps skip the objects they cannot reach: not with soft
    /// shadows (see [`SceneDistance::nearest`] below), where only the
    /// candidates are culled.
    steps: bool,
    /// Whether soft shadow rays may march with exact culling (see
    /// [`penumbra`](Culler::penumbra)).
    exact_penumbrae: bool,
    /// Half the hit epsilon: a step toward a plane lands this far above it,
    /// inside the band where marches stop (see `nearest`).
    band: f64,
}

impl<'p> Bounded<'p> {
    pub(crate) fn new(scene: &'p Prepared, settings: &Settings) -> Self {
        let steps = !matches!(settings.shadows, Shadows::Soft { .. });
        // A scene of few objects has no packet near more than a few.
        let exact_penumbrae = !steps && scene.objects.len() > PENUMBRA_CANDIDATES;
        Bounded { scene, steps, exact_penumbrae, band: 0.5 * settings.epsilon }
    }

    /// Per lane, how far a ray of `rays` can march: to its `t_max`, or to
    /// where it first meets one of the [walls](crate::planes::walls) it
    /// starts above and heads toward, whichever is nearer. A ray cannot
    /// cross such a plane (the scene's distance is at most the plane's, and
    /// so is every step: a step of the relaxed rule can be ω times that,
    /// which ω·t bounds); the objects beyond are then not candidates.
    /// Rounding is covered by the slack added to each height (as to every
    /// bound, [`cull_margin`]) and a relative margin of 10⁻³ on t. (A ray
    /// that starts below a wall does not move: the wall's distance there is
    /// negative.)
    #[inline(always)]
    pub(super) fn walled<L: Packet>(&self, rays: &Rays<L>) -> L {
        let scene = self.scene;
        if scene.walls.is_empty() {
            return rays.t_max;
        }
        let zero = L::of(0.0);
        // The nearest meeting so far, as height / approach (approach 0:
        // none), compared without dividing.
        let (mut height, mut approach) = (L::of(1.0), zero);
        let slack = L::of(scene.slack);
        for w in &scene.walls {
            let n = Vec3::new(L::constant(w[0]), L::constant(w[1]), L::constant(w[2]));
            let a = -rays.d.dot(n);
            let toward = a.gt(zero);
            // A wall no lane heads toward ends no segment (about half of
            // them, for a packet inside a room): its height is not needed.
            if !toward.any() {
                continue;
            }
            let h = rays.o.dot(n) - L::constant(w[3]) + slack;
            let nearer = h.gt(zero) & toward & (h * approach).lt(height * a);
            height = L::select(nearer, h, height);
            approach = L::select(nearer, a, approach);
        }
        let met = rays.active & approach.gt(zero);
        let relaxation = scene.relaxation.max(1.0);
        let t = height / L::select(met, approach, L::of(1.0)) * L::of(relaxation * (1.0 + 1e-3));
        L::select(met, t.min(rays.t_max), rays.t_max)
    }

    /// [`begin`](Culler::begin), unless more than `most` objects are chosen
    /// through the hierarchy: then it stops there and returns false.
    #[inline(always)]
    fn choose<L: Packet>(&self, rays: &Rays<L>, reach: f64, most: usize, c: &mut Candidates) -> bool {
        let scene = self.scene;
        let cull = Some(scene.slack + reach);
        let rays = &Rays { t_max: self.walled(rays), ..*rays };
        // Not with over-relaxed steps: their check (do the two points'
        // unbounding spheres overlap?) needs distances, not lengths along
        // the rays.
        let along = self.steps && scene.relaxation <= 1.0;
        if !scene.fill(rays, cull, self.steps && scene.planes.is_some(), along, most, c) {
            return false;
        }
        if c.list.iter().any(|c: &Candidate| !c.lipschitz) {
            // A distance estimator that is not 1-Lipschitz (the Mandelbulb's)
            // is not a distance: where a ray hits
            // it depends on every step before, and its normals (differences
            // of the estimator at the hit) on where exactly that is. A packet
            // that can reach one is not culled (nor are steps shortened),
            // so that it steps exactly as without culling and renders the
            // same image.
            scene.fill(rays, None, false, false, usize::MAX, c);
        }
        true
    }
}

impl<'p> Culler for Bounded<'p> {
    type Penumbra = Exact<'p>;

    fn scene(&self) -> &Prepared {
        self.scene
    }

    /// Soft shadow rays that can come near many objects march with exact
    /// culling. A penumbra is the least k·d/t over the points a shadow ray
    /// steps to, so it darkens wherever an object passes within d < t/k:
    /// this strategy's soft shadow rays evaluate every object within
    /// `dist/k` of their segments (`reach`) at every step, which far from
    /// the light is most of a scene (team 03's all.json, light 100 away,
    /// k = 3: 2,008 SDF evaluations a pixel). Exact steps are those of
    /// `--culling off` from the same start, and skip what a bound proves
    /// farther than the nearest; with a few candidates their bookkeeping
    /// costs more than it saves (bench96 and the showcase took 1.7x and 1.4x as
    /// long), so only packets with more than [`PENUMBRA_CANDIDATES`] take
    /// them.
    ///
    /// The choice is made as this strategy chooses its candidates, which
    /// stops at the first one too many: a packet that marches with them
    /// walks the hierarchy once (a count in a walk of its own before made
    /// bench96's soft shadows 6% slower), one that marches exactly stops
    /// early (choosing all of them first made team 03's all.json 1.3x slower).
    #[inline(always)]
    fn begin_penumbra<L: Packet>(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates) -> Option<Exact<'p>> {
        let most = if self.exact_penumbrae { PENUMBRA_CANDIDATES } else { usize::MAX };
        if self.choose(rays, reach, most, c) {
            return None;
        }
        let exact = Exact { scene: self.scene };
        exact.begin(rays, reach, c);
        Some(exact)
    }

    /// Chooses the objects the packet `rays` evaluates: those whose bound
    /// some ray passes within the margin plus `reach` of, before it meets a
    /// wall.
    #[inline(always)]
    fn begin<L: Packet>(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates) {
        self.choose(rays, reach, usize::MAX, c);
    }

    /// Distance to the scene and the nearest object's id (−1 for none), per
    /// lane, for rays at `t` (the active ones) that are at `p`, and how
    /// many objects that took.
    ///
    /// With bounded steps, objects whose span the rays have left, or that
    /// no step as long as the distance so far reaches, are left out: they
    /// cannot be hit within this step, so the step is safe, though it can be
    /// longer than the distance to them (the march needs fewer steps). Not
    /// with soft shadows: they sample the distance at every step of a shadow
    /// ray, from where the camera ray stopped, and both move with the steps
    /// (measured: 0.14% of the soft_shadows scene's pixels then moved by more
    /// than 1/255, in its penumbrae). With over-relaxed stepping a step can
    /// be ω times the distance, and so is the reach.
    #[inline(always)]
    fn nearest<L: Packet>(&self, at: &Probe<L>, c: &mut Candidates) -> (L, L, u32) {
        let Probe { p, dir, t, active, leaving } = *at;
        let scene = self.scene;
        let bounded = self.steps;
        let mut near = Nearest::<L>::new();
        let ninf = L::of(f64::NEG_INFINITY);
        let relaxation = scene.relaxation;
        // Bounds every ray has left cannot be hit again, except after an
        // over-relaxed step: it may have jumped across a bound, and the check
        // of that step (do the two points' unbounding spheres overlap?) needs
        // the distance to what it jumped over. Skipping it there let relaxed
        // steps pass through objects (found by the sweep: bench96's FLIP
        // 0.022 against 0.0007, tests/stepping.rs).
        let skip_behind = bounded && relaxation <= 1.0;
        // Per lane, how far this step can reach (−inf on inactive lanes). A
        // candidate entered beyond every lane's reach ends the list. Both
        // tests are lane compares, not horizontal minima or maxima (those
        // took 8% of a bench96 render, `perf record`).
        let mut reach = L::of(f64::INFINITY);
        let omega = L::of(relaxation);
        for (slot, cand) in c.list.iter().enumerate() {
            if bounded && !reach.ge(L::constant(cand.span.enter)).any() {
                break;
            }
            if skip_behind && !(active & t.le(L::constant(cand.span.leave))).any() {
                continue;
            }
            // A plane that no active lane's step reaches its own entry of:
            // the packet's entry is its earliest lane's, and a packet whose
            // lanes went far apart (reflections toward thousands of nearly
            // parallel planes) evaluated every plane one lane had come near
            // at every later step of every lane.
            if cand.entries != NO_ENTRIES && !reach.ge(L::load(&c.entries[cand.entries as usize])).any() {
                continue;
            }
            let mut d = scene.objects[cand.object as usize].distance(p);
            if cand.along
                && let Some(n) = &scene.plane_normals[cand.object as usize]
            {
                // A plane's distance is affine along a ray: a ray at height
                // d > 0 that nears it by `approach` per unit of t meets it
                // after d / approach, and one that does not near it never
                // does. So the step toward a plane is that length, not d: a
                // ray at a grazing angle reaches the ground in one step
                // instead of hundreds (the ground was four fifths of scene0's
                // steps). The step lands half an epsilon above the plane,
                // inside the band where marches stop, as a march that crept
                // down to it would have: landing on the plane itself moved
                // the hits (and the shadow rays that start from them) by
                // half an epsilon, enough to flip samples on shadow edges
                // (soft_shadows' interior PSNR fell 0.6 dB against the
                // reference). Within the band (d ≤ ε) it stays a hit.
                let approach = -dir.dot(Vec3::new(L::constant(n[0]), L::constant(n[1]), L::constant(n[2])));
                let nears = approach.gt(L::of(0.0));
                let scale = L::select(nears, L::of(1.0) / L::select(nears, approach, L::of(1.0)), L::of(NEVER));
                let band = L::of(self.band);
                d = L::select(d.gt(band + band), (d - band) * scale, d);
            }
            if bounded {
                // Each lane leaves the object it starts on where that lies
                // behind its tangent plane (see `leaving`):
                // its distance there is tiny at first and would only make
                // the first steps tiny (a shadow or reflection ray took most
                // of its steps climbing away from it), and the ray cannot
                // meet it again.
                let object = L::of(cand.object as f64);
                d = L::select(leaving.ge(object) & leaving.le(object), L::of(f64::INFINITY), d);
            }
            near.offer(cand.object, slot, d);
            if bounded {
                reach = L::select(active, t + near.best * omega, ninf);
            }
        }
        (near.best, near.id, near.evaluated)
    }

    /// Per lane, the object a shadow or reflection ray from a hit at `p`
    /// leaves, if bounded steps may leave it out (see `nearest`); −1 for
    /// none.
    ///
    /// Where an object lies behind the plane tangent to it at the hit
    /// (everywhere on a convex one, on the outer half of a torus:
    /// [`Shape::lies_behind_tangent_plane`](crate::sdf::Shape::lies_behind_tangent_plane)),
    /// these rays start off the surface and move away from that plane (a
    /// reflection has r·n = −d·n > 0; shadow rays go only to lights with
    /// n·l > 0, specialized, and a light behind the surface adds nothing
    /// anyway): they cannot meet it again. Only with bounded steps, whose
    /// steps already differ from the unculled march's; the estimated normal
    /// at an edge of a box is a blend of the faces' normals, still a normal
    /// of a plane the box lies behind.
    #[inline(always)]
    fn leaving<L: Packet>(&self, id: L, hit: L::Mask, p: Vec3<L>) -> L {
        if !self.steps {
            return L::of(-1.0);
        }
        L::from_fn(|i| {
            let object = id.lane(i);
            let at = || glam::DVec3::new(p.x.lane(i), p.y.lane(i), p.z.lane(i));
            if L::mask_lane(hit, i) && self.scene.objects[object as usize].lies_behind_tangent_plane(at()) {
                object
            } else {
                -1.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Culling;
    use crate::engine::simd::Unculled;
    use crate::scene::Scene;
    use glam::DVec3;

    /// Which object a ray from a hit at `p` on `id` leaves out, in f64 (one lane).
    fn left(scene: &Scene, settings: &Settings, id: usize, hit: bool, p: DVec3) -> f64 {
        let prepared = Prepared::new(scene, settings, Culling::Bounded, true);
        Bounded::new(&prepared, settings).leaving::<f64>(id as f64, hit, Vec3::<f64>::of(p))
    }

    /// A torus (placed and rotated), a box frame and a sphere: the sphere is
    /// left out wherever a ray leaves it, the torus only from the outer half
    /// of its tube (not near its rim, nor from the inner half), the box frame
    /// never; nothing from a lane that did not hit, and nothing with soft
    /// shadows (whose steps are not bounded).
    #[test]
    fn rays_leave_out_what_lies_behind_their_tangent_plane() {
        let scene = Scene::from_json(
            r#"{"camera": {"fov": 40, "position": {"x": 0, "y": 0, "z": -10}, "rotation": {"x": 0, "y": 0, "z": 0}},
                "pointlight": {"position": {"x": 0, "y": 10, "z": 0}, "emission": {"x": 1, "y": 1, "z": 1}},
                "objects": [
                  {"kind": "torus", "position": {"x": 3, "y": 5, "z": -2}, "rotation": {"x": 30, "y": 50, "z": 70},
                   "reflection": 0.5, "shininess": 1, "color": {"x": 1, "y": 1, "z": 1}, "params": {"r1": 2, "r2": 0.5}},
                  {"kind": "boxframe", "position": {"x": -4, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0},
                   "reflection": 0.5, "shininess": 1, "color": {"x": 1, "y": 1, "z": 1},
                   "params": {"extents": {"x": 1, "y": 1, "z": 1}, "thickness": 0.1}},
                  {"kind": "sphere", "position": {"x": 0, "y": -3, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0},
                   "reflection": 0.5, "shininess": 1, "color": {"x": 1, "y": 1, "z": 1}, "params": {"radius": 1}}
                ]}"#,
            "leaving.json",
        )
        .unwrap();
        let settings = scene.settings.clone();
        let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
        let torus = &prepared.objects[0];
        let to_local = torus.to_local.expect("rotated");
        // A point of the tube at angle `alpha` round it (0: the outer equator), in the world.
        let tube = |alpha: f64| {
            let local = DVec3::new(2.0 + 0.5 * alpha.to_radians().cos(), 0.5 * alpha.to_radians().sin(), 0.0);
            torus.position + to_local.transpose() * local
        };
        for (alpha, leaves) in [(0.0, true), (60.0, true), (-80.0, true), (88.0, false), (120.0, false), (180.0, false)]
        {
            let p = tube(alpha);
            assert!(torus.distance(Vec3::<f64>::of(p)).abs() < 1e-12, "{p} is on the torus");
            let expected = if leaves { 0.0 } else { -1.0 };
            assert_eq!(left(&scene, &settings, 0, true, p), expected, "torus at {alpha}° round the tube");
        }
        // On a bar of the box frame: a ray leaving it can meet the other bars.
        assert_eq!(left(&scene, &settings, 1, true, DVec3::new(-4.0, 1.0, 1.0)), -1.0, "box frame");
        let on_sphere = DVec3::new(0.0, -2.0, 0.0);
        assert_eq!(left(&scene, &settings, 2, true, on_sphere), 2.0, "sphere");
        assert_eq!(left(&scene, &settings, 2, false, on_sphere), -1.0, "a lane that did not hit");
        let soft = Settings { shadows: Shadows::Soft { k: 8.0 }, ..settings.clone() };
        assert_eq!(left(&scene, &soft, 2, true, on_sphere), -1.0, "soft shadows");
        assert_eq!(left(&scene, &soft, 0, true, tube(0.0)), -1.0, "soft shadows, torus");
    }

    /// A row of `n` small spheres (radius 0.5) along x at y = 1, 2 apart.
    fn row(n: usize) -> Scene {
        let spheres: Vec<String> = (0..n)
            .map(|i| {
                format!(
                    r#"{{"kind": "sphere", "position": {{"x": {}, "y": 1, "z": 0}}, "rotation": {{"x": 0, "y": 0, "z": 0}},
                    "reflection": 0, "shininess": 1, "color": {{"x": 1, "y": 1, "z": 1}}, "params": {{"radius": 0.5}}}}"#,
                    2 * i
                )
            })
            .collect();
        let json = format!(
            r#"{{"camera": {{"fov": 40, "position": {{"x": 0, "y": 5, "z": -10}}, "rotation": {{"x": 0, "y": 0, "z": 0}}}},
                "pointlight": {{"position": {{"x": 0, "y": 10, "z": 0}}, "emission": {{"x": 1, "y": 1, "z": 1}}}},
                "objects": [{}]}}"#,
            spheres.join(",")
        );
        Scene::from_json(&json, "row.json").unwrap()
    }

    /// A ray from near the start of the row (0.2 from the first spheres'
    /// surfaces) in direction `d`.
    fn from_the_row(d: DVec3) -> Rays<f64> {
        Rays {
            o: Vec3::<f64>::of(DVec3::new(-1.0, 1.0, 0.7)),
            d: Vec3::<f64>::of(d.normalize()),
            t_max: 200.0,
            active: true,
        }
    }

    /// Soft shadow rays that pass near more than [`PENUMBRA_CANDIDATES`]
    /// objects march with exact culling; those near fewer, hard shadow rays
    /// and scenes of few objects do not.
    #[test]
    fn soft_shadow_rays_near_many_objects_march_exactly() {
        // Along the row (within the reach of 0.5 of every sphere), or
        // straight up, away from it.
        let (along, up) = (from_the_row(DVec3::X), from_the_row(DVec3::Y));
        let exactly = |n: usize, shadows: Shadows, rays: &Rays<f64>, reach: f64| {
            let scene = row(n);
            let settings = Settings { shadows, ..scene.settings.clone() };
            let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
            Bounded::new(&prepared, &settings).begin_penumbra(rays, reach, &mut Candidates::default()).is_some()
        };
        let soft = Shadows::Soft { k: 8.0 };
        let n = PENUMBRA_CANDIDATES + 8;
        assert!(exactly(n, soft, &along, 0.5), "along a row of {n}");
        assert!(!exactly(n, soft, &up, 0.5), "away from the row");
        // Within the reach of the first seven only (x ≤ 12).
        let short = Rays { t_max: 14.0, ..along };
        assert!(!exactly(n, soft, &short, 0.5), "along the first seven");
        assert!(!exactly(n, Shadows::Hard, &along, 0.5), "hard shadows");
        assert!(!exactly(PENUMBRA_CANDIDATES, soft, &along, 0.5), "a row of {PENUMBRA_CANDIDATES}");
    }

    /// A soft shadow packet that marches with exact culling, chosen after
    /// bounded culling's own candidates, gets the distance and nearest
    /// object of every object, to the bit, all along its segment (reaches
    /// beyond and within exact culling's own margin).
    #[test]
    fn exact_penumbrae_are_the_distances_of_every_object() {
        let scene = row(PENUMBRA_CANDIDATES + 8);
        let settings = Settings { shadows: Shadows::Soft { k: 8.0 }, ..scene.settings.clone() };
        let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
        let bounded = Bounded::new(&prepared, &settings);
        // Every object's distance at every step, as `--culling off` evaluates them.
        let every = Unculled { scene: &prepared };
        for (reach, rays) in [
            (5.0, from_the_row(DVec3::X)),
            (5.0, from_the_row(DVec3::new(1.0, 0.02, -0.01))),
            (0.5, from_the_row(DVec3::X)),
        ] {
            let c = &mut Candidates::default();
            let exact = bounded.begin_penumbra(&rays, reach, c).expect("near every sphere: exact");
            for i in 0..400 {
                let t = 0.2 * i as f64;
                let p = rays.o + rays.d * t;
                let probe = Probe { p, dir: rays.d, t, active: true, leaving: -1.0 };
                let (d, id, _) = exact.nearest(&probe, c);
                let (best, nearest, _) = every.nearest(&probe, &mut Candidates::default());
                assert_eq!((d.to_bits(), id), (best.to_bits(), nearest), "reach {reach}, t = {t}");
            }
        }
    }

    /// Soft shadow packets begin their march through the strategy, as the
    /// integrator sees it ([`Culled`](super::super::Culled) as its scene
    /// distance): exact culling chooses their candidates as for any march,
    /// in place of what an earlier packet left; bounded culling hands a
    /// packet near many objects to exact culling.
    #[test]
    fn soft_shadow_packets_begin_through_the_strategy() {
        use crate::integrator::SceneDistance;
        let scene = row(PENUMBRA_CANDIDATES + 8);
        let settings = Settings { shadows: Shadows::Soft { k: 8.0 }, ..scene.settings.clone() };
        let (along, up) = (from_the_row(DVec3::X), from_the_row(DVec3::Y));
        let objects = |c: &Candidates| c.list.iter().map(|cand| cand.object).collect::<Vec<u32>>();
        let prepared = Prepared::new(&scene, &settings, Culling::Exact, true);
        let exact = super::super::Culled(Exact { scene: &prepared });
        let fresh = &mut Candidates::default();
        exact.0.begin(&along, 0.5, fresh);
        assert!(objects(fresh).len() > PENUMBRA_CANDIDATES, "along the row: {:?}", objects(fresh));
        let c = &mut Candidates::default();
        exact.0.begin(&up, 0.5, c);
        assert_ne!(objects(c), objects(fresh), "away from the row");
        assert!(SceneDistance::<f64>::begin_penumbra(&exact, &along, 0.5, c).is_none(), "exact stays exact");
        assert_eq!(objects(c), objects(fresh), "begun along the row");

        let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
        let bounded = super::super::Culled(Bounded::new(&prepared, &settings));
        let c = &mut Candidates::default();
        assert!(SceneDistance::<f64>::begin_penumbra(&bounded, &along, 0.5, c).is_some(), "handed to exact");
        assert_eq!(objects(c), objects(fresh), "exact culling's candidates");
    }

    /// A packet's segments end at the first wall they head toward (a plane
    /// around the camera, [`crate::planes::walls`]): an object beyond it is
    /// not a candidate, one before it is, and so is the wall.
    #[test]
    fn objects_beyond_a_wall_are_not_candidates() {
        let scene = super::super::test_scene(
            r#"{"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 0, -1], "displacement": -5}},
                        {"kind": "sphere", "position": [0, 0, 0], "params": {"radius": 1}},
                        {"kind": "sphere", "position": [0, 0, 10], "params": {"radius": 1}}"#,
        );
        let settings = scene.settings.clone();
        let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
        let rays =
            Rays { o: Vec3::<f64>::of(DVec3::new(0.0, 0.0, -10.0)), d: Vec3::of(DVec3::Z), t_max: 100.0, active: true };
        let c = &mut Candidates::default();
        Bounded::new(&prepared, &settings).begin(&rays, 0.0, c);
        let mut chosen: Vec<u32> = c.list.iter().map(|c| c.object).collect();
        chosen.sort();
        assert_eq!(chosen, [0, 1], "the wall and the sphere before it");
    }

    /// A packet's segments end where they meet the nearest wall (a ground
    /// plane below the camera, a wall at x = 50 in front of it), not
    /// before, from steep to grazing rays (at a grazing angle the slack
    /// added to the height is many units of t), and not much after; rays
    /// that head away from the walls, or start below one, keep their `t_max`.
    #[test]
    fn segments_end_just_beyond_the_nearest_wall_they_meet() {
        let json = r#"{"camera": {"fov": 40, "position": [0, 3, -10], "rotation": [0, 0, 0]},
            "pointlight": {"position": [0, 5, -5], "emission": [1, 1, 1]},
            "objects": [{"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": 0}},
                        {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [-1, 0, 0], "displacement": -50}},
                        {"kind": "sphere", "position": [0, 1, 0], "params": {"radius": 1}}]}"#;
        let scene = Scene::from_json(json, "walls.json").unwrap();
        let settings = scene.settings.clone();
        let prepared = Prepared::new(&scene, &settings, Culling::Bounded, true);
        assert_eq!(prepared.walls.len(), 2, "the ground and the wall ahead are walls");
        let bounded = Bounded::new(&prepared, &settings);
        let ray =
            |o: DVec3, d: DVec3| Rays { o: Vec3::<f64>::of(o), d: Vec3::of(d.normalize()), t_max: 1e6, active: true };
        let o = DVec3::new(0.0, 3.0, -10.0);
        // Steep rays meet the ground first, grazing ones the wall; some at
        // 45° to the wall, where its approach is not near 1, and two that
        // meet the ground at t ≈ 43 and 47, before the wall (where sums or
        // ratios in place of the products below would choose the wall).
        for (down, side) in [(0.5, 0.0), (0.05, 0.0), (0.005, 0.0), (0.07, 0.0), (0.09, 1.0), (0.5, 1.0), (0.005, 1.0)]
        {
            let rays = ray(o, DVec3::new(1.0, -down, side));
            let (ground, wall) = (3.0 / -rays.d.y, 50.0 / rays.d.x);
            let meets = ground.min(wall);
            let end = bounded.walled(&rays);
            assert!(end >= meets && end <= 1.01 * meets, "heading down {down}: ends at {end}, meets a wall at {meets}");
        }
        assert_eq!(bounded.walled(&ray(o, DVec3::new(-1.0, 0.1, 0.0))), 1e6, "heading away from both");
        assert_eq!(bounded.walled(&ray(DVec3::new(0.0, -1.0, 0.0), -DVec3::Y)), 1e6, "below the ground");
    }

    /// The ground y = 0 alone, seen from 3 above it.
    fn ground() -> Scene {
        let json = r#"{"camera": {"fov": 40, "position": [0, 3, -10], "rotation": [0, 0, 0]},
            "pointlight": {"position": [0, 5, -5], "emission": [1, 1, 1]},
            "objects": [{"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": 0}}]}"#;
        Scene::from_json(json, "ground.json").unwrap()
    }

    /// A bounded step toward a plane is the ray's length to it (less half
    /// an epsilon of height); not with soft shadows (whose steps are not
    /// bounded) nor with over-relaxation (whose check needs distances):
    /// there it is the plane's distance.
    #[test]
    fn bounded_steps_toward_a_plane_are_lengths_along_the_ray() {
        let scene = ground();
        let d = DVec3::new(1.0, -0.1, 0.0).normalize();
        let o = DVec3::new(0.0, 1.0, 0.0);
        let step = |settings: &Settings| {
            let prepared = Prepared::new(&scene, settings, Culling::Bounded, true);
            let bounded = Bounded::new(&prepared, settings);
            let rays = Rays { o: Vec3::<f64>::of(o), d: Vec3::of(d), t_max: 100.0, active: true };
            let c = &mut Candidates::default();
            bounded.begin(&rays, 0.0, c);
            let probe = Probe { p: rays.o, dir: rays.d, t: 0.0, active: true, leaving: -1.0 };
            (bounded.nearest(&probe, c).0, bounded.band)
        };
        let (length, band) = step(&scene.settings);
        let expected = (1.0 - band) / -d.y;
        assert!((length - expected).abs() < 1e-12 * expected, "default: {length}, not {expected}");
        let soft = Settings { shadows: Shadows::Soft { k: 8.0 }, ..scene.settings.clone() };
        assert_eq!(step(&soft).0, 1.0, "soft shadows: the height above the plane");
        let stepping = crate::stepping::Stepping { relaxation: 1.5, ..scene.settings.stepping };
        let relaxed = Settings { stepping, ..scene.settings.clone() };
        assert_eq!(step(&relaxed).0, 1.0, "over-relaxed: the height above the plane");
    }

    /// Within two bands of a plane (here 1.5 bands above the ground, on a
    /// ray falling at 1 in 10) a bounded step is the plane's distance: a
    /// hit, not the length along the ray to half a band above it.
    #[test]
    fn a_bounded_step_within_two_bands_of_a_plane_is_its_distance() {
        let scene = ground();
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Bounded, true);
        let bounded = Bounded::new(&prepared, &scene.settings);
        let height = 1.5 * bounded.band;
        let (o, d) = (DVec3::new(0.0, height, 0.0), DVec3::new(1.0, -0.1, 0.0).normalize());
        let rays = Rays { o: Vec3::<f64>::of(o), d: Vec3::of(d), t_max: 100.0, active: true };
        let c = &mut Candidates::default();
        bounded.begin(&rays, 0.0, c);
        let probe = Probe { p: rays.o, dir: rays.d, t: 0.0, active: true, leaving: -1.0 };
        assert_eq!(bounded.nearest(&probe, c).0, height);
    }

    /// A bounded step evaluates every candidate entered before its reach
    /// (t plus the nearest distance so far), in entry order. At t = 10 on a
    /// ray along x, sphere 0 (entered first, at 6.1) is 0.9 away and sphere 1
    /// (entered at 9.2, within the reach 10.9) 0.2: the step is 0.2, and
    /// sphere 2, entered at 10.5 beyond the reach 10.2 that leaves, is not
    /// evaluated.
    #[test]
    fn a_bounded_step_evaluates_the_candidates_entered_within_its_reach() {
        let scene = super::super::test_scene(
            r#"{"kind": "sphere", "position": [8.1, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [11.2, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [12.5, 0, 0], "params": {"radius": 1}}"#,
        );
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Bounded, true);
        let bounded = Bounded::new(&prepared, &scene.settings);
        let rays = Rays { o: Vec3::<f64>::of(DVec3::ZERO), d: Vec3::of(DVec3::X), t_max: 100.0, active: true };
        let c = &mut Candidates::default();
        bounded.begin(&rays, 1.0, c);
        assert_eq!(c.list.iter().map(|c| c.object).collect::<Vec<_>>(), [0, 1, 2]);
        let t = 10.0;
        let probe = Probe { p: rays.o + rays.d * t, dir: rays.d, t, active: true, leaving: -1.0 };
        let (d, id, evaluated) = bounded.nearest(&probe, c);
        assert_eq!((id, evaluated), (1.0, 2));
        assert!((d - 0.2).abs() < 1e-12, "{d}");
        // Over-relaxed (ω = 1.5), with sphere 0 now 0.95 away, the reach is
        // t + ω · 0.95 = 11.425: sphere 1, 0.9 away and entered at about
        // 10.97, is within it (and beyond t + 0.95 / ω).
        let scene = super::super::test_scene(
            r#"{"kind": "sphere", "position": [8.05, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [11.166, 1.5, 0], "params": {"radius": 1}}"#,
        );
        let stepping = crate::stepping::Stepping { relaxation: 1.5, ..scene.settings.stepping };
        let relaxed = Settings { stepping, ..scene.settings.clone() };
        let prepared = Prepared::new(&scene, &relaxed, Culling::Bounded, true);
        let bounded = Bounded::new(&prepared, &relaxed);
        bounded.begin(&rays, 0.5, c);
        let entry = c.list[1].span.enter.wide();
        assert!(entry > t + 0.95 / 1.5 && entry < t + 0.95 * 1.5, "sphere 1 entered at {entry}");
        let (d, id, _) = bounded.nearest(&probe, c);
        assert_eq!(id, 1.0, "{d}");
    }

    /// In a scene of many planes (40, in a tree) each candidate plane keeps
    /// its lanes' entries, and a step leaves out only the planes no lane's
    /// step reaches the entry of. The first step of a ray from the origin
    /// is the length along it to the plane it meets first (less the band's
    /// share), as a test of each plane gives.
    #[test]
    fn with_many_planes_a_step_leaves_out_only_the_planes_it_cannot_reach() {
        let (planes, scene) = super::super::planes_around(40);
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Bounded, true);
        assert!(prepared.planes.is_some(), "the planes are in a tree");
        let bounded = Bounded::new(&prepared, &scene.settings);
        for i in 0..8 {
            let d = planes[i * 5].0 * -1.0 + DVec3::new(0.1, 0.2, 0.3) * (i as f64 - 4.0) * 0.1;
            let rays = Rays { o: Vec3::<f64>::of(DVec3::ZERO), d: Vec3::of(d.normalize()), t_max: 100.0, active: true };
            let c = &mut Candidates::default();
            bounded.begin(&rays, 0.0, c);
            assert!(!c.entries.is_empty(), "ray {i}: the candidate planes keep their entries");
            // Heights above each plane, and lengths to half a band above it.
            let meets = planes
                .iter()
                .filter_map(|(n, far)| {
                    let approach = -rays.d.dot(Vec3::of(*n));
                    (approach > 0.0).then(|| (far - bounded.band) / approach)
                })
                .fold(f64::INFINITY, f64::min);
            let probe = Probe { p: rays.o, dir: rays.d, t: 0.0, active: true, leaving: -1.0 };
            let step = bounded.nearest(&probe, c).0;
            assert!((step - meets).abs() < 1e-9 * meets, "ray {i}: a step of {step}, the first plane at {meets}");
        }
    }

    /// A bounded step leaves out a candidate whose span every ray has left:
    /// it cannot be hit again. A soft shadow ray's steps sample the distance
    /// (the penumbra is the least k·d/t over them), so they evaluate it: a
    /// ray along x past a sphere at x = 5 gets, at t = 10, the sphere's
    /// distance with soft shadows (that of every object, to the bit) and
    /// none without.
    #[test]
    fn only_soft_shadow_steps_evaluate_a_candidate_left_behind() {
        let scene =
            super::super::test_scene(r#"{"kind": "sphere", "position": [5, 0.4, 0], "params": {"radius": 0.5}}"#);
        let step = |settings: &Settings| {
            let prepared = Prepared::new(&scene, settings, Culling::Bounded, true);
            let bounded = Bounded::new(&prepared, settings);
            let rays = Rays { o: Vec3::<f64>::of(DVec3::ZERO), d: Vec3::of(DVec3::X), t_max: 100.0, active: true };
            let c = &mut Candidates::default();
            bounded.begin(&rays, 0.0, c);
            assert_eq!(c.list.len(), 1, "the sphere is a candidate");
            assert!(c.list[0].span.leave.wide() < 10.0, "and left behind at t = 10");
            let probe = Probe { p: rays.o + rays.d * 10.0, dir: rays.d, t: 10.0, active: true, leaving: -1.0 };
            let every = Unculled { scene: &prepared }.nearest(&probe, &mut Candidates::default());
            (bounded.nearest(&probe, c), every)
        };
        let ((d, id, _), (best, nearest, _)) = step(&scene.settings);
        assert_eq!((d, id), (f64::INFINITY, -1.0), "hard shadows: left out");
        assert!(best < 5.0, "it is {best} away");
        let soft = Settings { shadows: Shadows::Soft { k: 8.0 }, ..scene.settings.clone() };
        let ((d, id, _), (best, nearest_soft, _)) = step(&soft);
        assert_eq!((d.to_bits(), id), (best.to_bits(), nearest_soft), "soft shadows: evaluated");
        assert_eq!(nearest_soft, nearest);
    }
}
