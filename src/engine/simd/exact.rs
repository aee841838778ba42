//! Exact culling (`--culling exact`): a step evaluates only the objects
//! that may be nearer than the nearest found so far, so its distance and
//! nearest object are those of every object, to the last bit; what it
//! skips, it skips by a lower bound of the distance.

use super::bounds::{Bound, Span, box_may_be_nearer, inlined};
use super::candidates::{Candidate, Candidates, NO_ENTRIES};
use super::{Culler, Nearest, Prepared};
use crate::integrator::{Probe, Rays};
use crate::real::{Mask, Packet};
use crate::vector::Vec3;

/// The exact-culling strategy over a prepared scene.
pub(crate) struct Exact<'p> {
    pub(super) scene: &'p Prepared,
}

impl Culler for Exact<'_> {
    type Penumbra = Self;

    fn scene(&self) -> &Prepared {
        self.scene
    }

    /// Chooses the candidates: the objects whose bound some ray passes
    /// within the margin of. Exact steps evaluate whatever may be nearer,
    /// candidate or not: no reach or special case is needed.
    #[inline(always)]
    fn begin<L: Packet>(&self, rays: &Rays<L>, _reach: f64, c: &mut Candidates) {
        let scene = self.scene;
        scene.fill(rays, Some(scene.exact_margin), false, false, usize::MAX, c);
        c.start(scene.objects.len());
        // Each record starts from the candidate's bound at the rays'
        // origins, so that a candidate far along the rays is skipped by
        // its line until the rays come near.
        let zero = L::of(0.0);
        for ((cand, record), line) in c.list.iter().zip(c.records.iter_mut()).zip(c.lines.iter_mut()) {
            if cand.lipschitz {
                let (bound, slope) = self.bound_line(cand.object, rays.o, rays.d);
                record.keep(bound, slope, zero, rays.active);
                *line = record.line;
            }
        }
    }

    /// The same distance and id as evaluating every object, from the
    /// objects that may be nearer.
    ///
    /// An object is skipped only where, on every active lane, a lower bound
    /// of its distance exceeds the nearest distance found so far plus the
    /// rounding slack, so that it could not have changed the minimum. The
    /// bounds, cheapest first:
    /// - outside its span, a ray is more than the culling margin from an
    ///   object's bound, and so is every ray from every object that is not a
    ///   candidate;
    /// - the candidate's [`Record`]: per lane, a line in t below its
    ///   distance (not for the Mandelbulb, whose estimator is not
    ///   1-Lipschitz);
    /// - outside its bound, every shape's distance is at least the distance
    ///   to the bound (the SDFs are exact, and the Mandelbulb's bound is
    ///   where it returns the distance to its ball); a plane's bound is its
    ///   distance.
    ///
    /// Where a lane's distance is beyond the margin, the objects that are not
    /// candidates are searched too, through the hierarchy.
    #[inline(always)]
    fn nearest<L: Packet>(&self, at: &Probe<L>, c: &mut Candidates) -> (L, L, u32) {
        let Probe { p, dir, t, active, .. } = *at;
        let scene = self.scene;
        let (inf, ninf) = (L::of(f64::INFINITY), L::of(f64::NEG_INFINITY));
        let first = L::select(active, t, inf).min_lane();
        let last = L::select(active, t, ninf).max_lane();
        let slack = L::of(scene.slack);
        // Every lane is at least this far from the bounds of the objects
        // that are not candidates, and from those it is outside the span of.
        let beyond = scene.exact_margin - scene.slack;
        c.step += 1;
        let step = c.step;
        let mut near = Nearest::<L>::new();
        // The nearest candidates of the last step come first (the nearest of
        // at most two lanes): the distance found is then small from the
        // start, and most candidates are skipped by one scalar comparison.
        let leads = L::load(&c.leads);
        let mut lead = [usize::MAX; 2];
        let mut todo = active & leads.ge(L::of(0.0));
        for slot in &mut lead {
            let Some(lane) = (0..L::LANES).find(|&i| L::mask_lane(todo, i)) else { break };
            *slot = leads.lane(lane) as usize;
            let at = L::of(*slot as f64);
            todo = todo & !(leads.ge(at) & leads.le(at));
        }
        let mut leading = lead.into_iter().filter(|&slot| slot != usize::MAX);
        // Then every candidate, with a first pass over the least bounds
        // alone, 64 at a time; then, if the objects that are not candidates
        // may be nearer, a search through the hierarchy makes candidates of
        // them, and the pass goes on over those. One loop with one place
        // that evaluates: the SDFs are inlined there, once per kernel.
        let mut base = 0;
        let mut bits = 0u64;
        let mut searched = false;
        // The largest distance of an active lane so far.
        let mut worst = f64::INFINITY;
        loop {
            let slot = if let Some(slot) = leading.next() {
                slot
            } else if bits != 0 {
                let slot = base - 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                slot
            } else if base < c.lines.len() {
                let limit = worst + scene.slack;
                let chunk = &c.lines[base..c.lines.len().min(base + 64)];
                for (i, line) in chunk.iter().enumerate() {
                    bits |= ((line.least(first, last) <= limit) as u64) << i;
                }
                base += 64;
                continue;
            } else if !searched {
                // The objects that are not candidates are farther than
                // `beyond`, and than what the last search left.
                let rest = (L::load(&c.rest) - t).max(L::of(beyond));
                if !(active & rest.le(near.best + slack)).any() {
                    break;
                }
                searched = true;
                let planes_beyond = c.planes_beyond;
                // Every object that may be nearer than the distance so far
                // becomes a candidate, and the next steps bound it by its
                // own record. The distance falls as objects are promoted (by
                // an upper bound of theirs), and so does the reach of the
                // search. Promoting farther objects too (up to twice the
                // distance, as this did first) saves searches at later steps
                // but makes every step test more records: at 10,000 objects
                // each step then tested ten times more candidates, and the
                // render took 1.8x as long (docs/benchmarks.md).
                let upper = std::cell::Cell::new(near.best);
                let reach = inlined(
                    #[inline(always)]
                    || upper.get().max(L::of(0.0)),
                );
                base = c.list.len();
                let mut offer = inlined(
                    #[inline(always)]
                    |object: u32| {
                        if !c.is_candidate(object) && self.may_be_nearer(object, p, reach(), active) {
                            let lipschitz = scene.lipschitz[object as usize];
                            c.promote(Candidate {
                                span: Span::ALWAYS,
                                object,
                                lipschitz,
                                entries: NO_ENTRIES,
                                along: false,
                            });
                            upper.set(upper.get().min(self.upper_distance(object, p)));
                        }
                    },
                );
                // The planes that are not candidates are at least
                // `planes_beyond` from every point of the segments.
                if planes_beyond - scene.slack <= L::select(active, reach(), ninf).max_lane() {
                    for &object in &scene.unbounded {
                        offer(object);
                    }
                }
                scene.bvh.visit(
                    #[inline(always)]
                    |b| box_may_be_nearer(b, p, reach(), scene.slack, active),
                    offer,
                );
                // What was not made a candidate is farther than `reach`.
                (reach() + t).store(&mut c.rest);
                continue;
            } else {
                break;
            };
            let (cand, record) = (c.list[slot], &c.records[slot]);
            if record.step == step {
                continue;
            }
            if record.line.least(first, last) > worst + scene.slack {
                continue;
            }
            if worst <= beyond && (cand.span.enter.wide() > last || cand.span.leave.wide() < first) {
                continue;
            }
            if !(active & record.at(t).le(near.best + slack)).any() {
                continue;
            }
            let record = &mut c.records[slot];
            let (bound, slope) = self.bound_line(cand.object, p, dir);
            if !(active & bound.le(near.best.max(L::of(0.0)))).any() {
                // A lower bound found without evaluating.
                if cand.lipschitz {
                    record.keep(bound, slope, t, active);
                }
            } else {
                let d = scene.objects[cand.object as usize].distance(p);
                near.offer(cand.object, slot, d);
                record.step = step;
                if cand.lipschitz {
                    // A plane's distance is exactly its line.
                    let slope = if scene.bounds[cand.object as usize].is_plane() { slope } else { L::of(-1.0) };
                    record.keep(d, slope, t, active);
                }
                worst = L::select(active, near.best, ninf).max_lane();
            }
            c.lines[slot] = record.line;
        }
        near.slot.store(&mut c.leads);
        (near.best, near.id, near.evaluated)
    }
}

impl Exact<'_> {
    /// A lower bound of the distance to `object` at `p`, and its slope
    /// along `dir` (a unit vector), from the object's bound: for a ball, the
    /// distance to it less the slack (for the Mandelbulb a bound only
    /// outside the ball); for a plane, its distance less the slack, whose
    /// slope is exact.
    #[inline(always)]
    fn bound_line<L: Packet>(&self, object: u32, p: Vec3<L>, dir: Vec3<L>) -> (L, L) {
        match self.scene.bounds[object as usize] {
            Bound::Ball { center, radius } => {
                let v = p - Vec3::of(center);
                let len = v.length();
                let zero = L::of(0.0);
                // At the centre the tangent's slope is anywhere in [−1, 1].
                let slope = L::select(len.gt(zero), v.dot(dir) / L::select(len.gt(zero), len, L::of(1.0)), L::of(-1.0));
                (len - L::of(radius + self.scene.slack), slope.max(L::of(-1.0)).min(L::of(1.0)))
            }
            Bound::HalfSpace(h) => (h.height(p, self.scene.slack), dir.dot(Vec3::of(h.normal))),
        }
    }

    /// An upper bound of the distance to `object` at `p` (roughly: it is
    /// only used to narrow a search): for a plane its distance, otherwise
    /// the distance to its position plus the SDF there.
    #[inline(always)]
    fn upper_distance<L: Packet>(&self, object: u32, p: Vec3<L>) -> L {
        match self.scene.bounds[object as usize] {
            Bound::Ball { center, .. } => {
                (p - Vec3::of(center)).length() + L::of(self.scene.centre_distance[object as usize])
            }
            Bound::HalfSpace(h) => h.height(p, 0.0),
        }
    }

    /// Whether `object` may be nearer than `best` to some active lane at `p`.
    #[inline(always)]
    fn may_be_nearer<L: Packet>(&self, object: u32, p: Vec3<L>, best: L, active: L::Mask) -> bool {
        match self.scene.bounds[object as usize] {
            Bound::Ball { center, radius } => {
                // No square root: |p − c| ≤ R + slack + max(best, 0).
                let r = best.max(L::of(0.0)) + L::of(radius + self.scene.slack);
                (active & (p - Vec3::of(center)).length_squared().le(r * r)).any()
            }
            // The plane's own distance, less the slack.
            Bound::HalfSpace(h) => (active & h.height(p, self.scene.slack).le(best.max(L::of(0.0)))).any(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Culling;
    use crate::engine::simd::Unculled;
    use crate::integrator::SceneDistance;
    use glam::DVec3;

    /// A march that goes back in t (an over-relaxed step that overshot)
    /// forgets its candidates' lower bounds (`rewind`): each holds only from
    /// where it was made on. Marched along x to t = 30 and then again from
    /// the start, past a sphere at x = 5 and one at x = 30, every step's
    /// distance and nearest object are those of every object, to the bit.
    #[test]
    fn a_march_sent_back_gets_the_distances_of_every_object() {
        let scene = two_spheres([5.0, 1.0, 0.0], [30.0, 1.0, 0.0], 0.5);
        let settings = scene.settings.clone();
        let prepared = Prepared::new(&scene, &settings, Culling::Exact, true);
        // Through the integrator's interface, as a march calls it.
        let exact = super::super::Culled(Exact { scene: &prepared });
        // Every object's distance at every step, as `--culling off` evaluates them.
        let every = Unculled { scene: &prepared };
        let rays = Rays { o: Vec3::<f64>::of(DVec3::ZERO), d: Vec3::of(DVec3::X), t_max: 100.0, active: true };
        let c = &mut Candidates::default();
        SceneDistance::<f64>::begin(&exact, &rays, true, 0.0, c);
        for pass in 0..2 {
            for i in 0..=60 {
                let t = 0.5 * i as f64;
                let p = rays.o + rays.d * t;
                let probe = Probe { p, dir: rays.d, t, active: true, leaving: -1.0 };
                let (d, id, _) = exact.nearest(&probe, c);
                let (best, nearest, _) = every.nearest(&probe, &mut Candidates::default());
                assert_eq!((d.to_bits(), id), (best.to_bits(), nearest), "pass {pass}, t = {t}");
            }
            SceneDistance::<f64>::rewind(&exact, c);
        }
    }

    /// Marches packets of `L` through 80 random spheres and a ground plane
    /// with exact culling, stepping by the distance it finds: at every step
    /// each lane's distance and nearest object are those of every object,
    /// to the bit. Returns the steps taken.
    fn exact_marches_agree<L: Packet>(seed: u64) -> usize {
        let mut rng = crate::rng::Rng::new(seed);
        let mut objects: Vec<String> = (0..80)
            .map(|_| {
                let (x, y, z) = (rng.uniform(-10.0, 10.0), rng.uniform(-3.0, 6.0), rng.uniform(-10.0, 10.0));
                let r = rng.uniform(0.2, 1.5);
                format!(r#"{{"kind": "sphere", "position": [{x}, {y}, {z}], "params": {{"radius": {r}}}}}"#)
            })
            .collect();
        objects.push(
            r#"{"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -4}}"#.into(),
        );
        let scene = super::super::test_scene(&objects.join(","));
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let exact = Exact { scene: &prepared };
        let every = Unculled { scene: &prepared };
        let mut steps = 0;
        for _ in 0..6 {
            // A packet from near the camera toward a small patch.
            let aim = DVec3::new(rng.uniform(-8.0, 8.0), rng.uniform(-4.0, 4.0), rng.uniform(-8.0, 8.0));
            let dirs: Vec<DVec3> = (0..L::LANES)
                .map(|_| {
                    (aim + DVec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.0)
                        - DVec3::new(0.0, 1.0, -30.0))
                    .normalize()
                })
                .collect();
            let o = Vec3::<L>::of(DVec3::new(0.0, 1.0, -30.0));
            let d = Vec3::new(L::from_fn(|i| dirs[i].x), L::from_fn(|i| dirs[i].y), L::from_fn(|i| dirs[i].z));
            let t_max = L::of(100.0);
            let rays = Rays { o, d, t_max, active: L::mask_from_fn(|_| true) };
            let c = &mut Candidates::default();
            exact.begin(&rays, 0.0, c);
            let (mut t, mut active) = (L::of(0.0), rays.active);
            for _ in 0..300 {
                if !active.any() {
                    break;
                }
                let probe = Probe { p: o + d * t, dir: d, t, active, leaving: L::of(-1.0) };
                let (dist, id, _) = exact.nearest(&probe, c);
                let (best, nearest, _) = every.nearest(&probe, &mut Candidates::default());
                for i in (0..L::LANES).filter(|&i| L::mask_lane(active, i)) {
                    assert_eq!(
                        (dist.lane(i).to_bits(), id.lane(i)),
                        (best.lane(i).to_bits(), nearest.lane(i)),
                        "seed {seed}, step {steps}, lane {i} at t = {}",
                        t.lane(i)
                    );
                }
                t = L::select(active, t + dist, t);
                active = active & dist.ge(L::of(1e-3)) & t.le(t_max);
                steps += 1;
            }
        }
        steps
    }

    #[test]
    fn exact_marches_through_many_spheres_get_the_distances_of_every_object() {
        for seed in 0..4 {
            let steps = exact_marches_agree::<crate::simd::Lanes<f64, 4>>(seed)
                + exact_marches_agree::<crate::simd::Lanes<f32, 8>>(seed);
            assert!(steps > 100, "seed {seed}: {steps} steps");
        }
    }

    /// A sphere of radius 0.5 at (1, 2, 3) and the plane y = −4.
    fn sphere_and_ground() -> crate::scene::Scene {
        super::super::test_scene(
            r#"{"kind": "sphere", "position": [1, 2, 3], "params": {"radius": 0.5}},
               {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -4}}"#,
        )
    }

    /// A ball's lower bound is the distance to it less the slack, falling
    /// or rising along the ray as the tangent of the distance to its centre
    /// (v · dir / |v|), and by −1 from the centre itself; a plane's is its
    /// height less the slack, at the slope of the ray against its normal.
    #[test]
    fn bound_lines_are_the_distance_to_the_bound_and_its_tangent() {
        let scene = sphere_and_ground();
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let exact = Exact { scene: &prepared };
        let slack = prepared.slack;
        let at = |x, y, z| Vec3::<f64>::of(DVec3::new(x, y, z));
        let (bound, slope) = exact.bound_line(0, at(4.0, 6.0, 3.0), at(1.0, 0.0, 0.0));
        assert!((bound - (5.0 - 0.5 - slack)).abs() < 1e-12 && (slope - 0.6).abs() < 1e-12, "{bound}, {slope}");
        let (bound, slope) = exact.bound_line(0, at(4.0, 6.0, 3.0), at(0.0, -1.0, 0.0));
        assert!((bound - (5.0 - 0.5 - slack)).abs() < 1e-12 && (slope + 0.8).abs() < 1e-12, "{bound}, {slope}");
        assert_eq!(exact.bound_line(0, at(1.0, 2.0, 3.0), at(0.0, 0.0, 1.0)), (-0.5 - slack, -1.0));
        let d = DVec3::new(1.0, -1.0, 0.0).normalize();
        let (bound, slope) = exact.bound_line(1, at(0.0, 2.0, 0.0), Vec3::of(d));
        assert!((bound - (6.0 - slack)).abs() < 1e-12 && (slope - d.y).abs() < 1e-12, "{bound}, {slope}");
    }

    /// The search's tests of an object that is not a candidate, by hand: an
    /// upper bound of its distance (a sphere's is its distance), and
    /// whether it may be nearer than `best` (within best + radius + slack
    /// of the centre; a plane within best + slack), on active lanes only.
    #[test]
    fn the_search_bounds_an_object_from_above_and_from_below() {
        let scene = sphere_and_ground();
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let exact = Exact { scene: &prepared };
        let slack = prepared.slack;
        let p = Vec3::<f64>::of(DVec3::new(4.0, 6.0, 3.0));
        assert!((exact.upper_distance(0, p) - 4.5).abs() < 1e-12, "{}", exact.upper_distance(0, p));
        assert_eq!(exact.upper_distance(1, p), 10.0);
        // The sphere's centre is 5 away: nearer than a best of 4.5 less half
        // a slack, not 4.5 less two slacks.
        assert!(exact.may_be_nearer(0, p, 4.5 - 0.5 * slack, true));
        assert!(!exact.may_be_nearer(0, p, 4.5 - 2.0 * slack, true));
        assert!(!exact.may_be_nearer(0, p, -1.0, true));
        assert!(!exact.may_be_nearer(0, p, 10.0, false), "an inactive lane");
        assert!(exact.may_be_nearer(1, p, 10.0 - 0.5 * slack, true));
        assert!(!exact.may_be_nearer(1, p, 10.0 - 2.0 * slack, true));
        assert!(!exact.may_be_nearer(1, p, 20.0, false), "an inactive lane");
    }

    /// The scene of two spheres of radius `r`, centred at `a` and `b`.
    fn two_spheres(a: [f64; 3], b: [f64; 3], r: f64) -> crate::scene::Scene {
        let sphere = |c: [f64; 3]| format!(r#"{{"kind": "sphere", "position": {c:?}, "params": {{"radius": {r}}}}}"#);
        super::super::test_scene(&format!("{}, {}", sphere(a), sphere(b)))
    }

    /// One ray from the origin along `d`, as a packet of one lane.
    fn from_origin(d: DVec3) -> Rays<f64> {
        Rays { o: Vec3::of(DVec3::ZERO), d: Vec3::of(d), t_max: 100.0, active: true }
    }

    /// Exact culling's step at `t` along `rays`, which must be every
    /// object's to the bit: returns its distance and object.
    fn step_agrees(prepared: &Prepared, rays: &Rays<f64>, t: f64, c: &mut Candidates) -> (f64, f64) {
        let probe = Probe { p: rays.o + rays.d * t, dir: rays.d, t, active: true, leaving: -1.0 };
        let (d, id, _) = Exact { scene: prepared }.nearest(&probe, c);
        let (best, nearest, _) = Unculled { scene: prepared }.nearest(&probe, &mut Candidates::default());
        assert_eq!((d.to_bits(), id), (best.to_bits(), nearest), "t = {t}");
        (d, id)
    }

    /// What a search through the hierarchy leaves out is at least its reach
    /// less the way gone since: the bound falls by one per unit of t. Two
    /// small spheres off a ray along x, neither a candidate: `a` behind the
    /// origin, 1 away, is promoted by the first step's search; `n`, 1.17
    /// away, is not. Half a unit on, `a` is 1.5 away and `n` 0.68, which
    /// only a new search finds (the bound 1 − 0.5 is below 1.5).
    #[test]
    fn a_search_is_repeated_once_the_way_gone_reaches_its_reach() {
        let scene = two_spheres([-1.05, 0.0, 0.0], [1.2, 0.2, 0.0], 0.05);
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        assert!(prepared.exact_margin < 0.15, "the ray passes 0.2 from n's centre: {}", prepared.exact_margin);
        let rays = from_origin(DVec3::X);
        let c = &mut Candidates::default();
        Exact { scene: &prepared }.begin(&rays, 0.0, c);
        assert!(c.list.is_empty(), "no candidates");
        for (t, nearest) in [(0.0, 0.0), (0.5, 1.0)] {
            assert_eq!(step_agrees(&prepared, &rays, t, c).1, nearest, "t = {t}");
        }
    }

    /// A candidate whose lower bound is within one slack below the nearest
    /// distance so far is evaluated: the slack covers the rounding of the
    /// bounds, so a bound just below the nearest is not proof of being
    /// farther. Along x, `a` (2 off the ray at x = 1) is the nearest at t = 0
    /// and so is evaluated first at t = 1, 1.5 away; `b`, ahead on the ray,
    /// is then 1.5 − slack / 2 away, exactly its line from t = 0.
    #[test]
    fn a_candidate_just_nearer_than_the_nearest_so_far_is_evaluated() {
        // The slack depends on the objects only through their bounding radii
        // and the scene's extent (here the camera's and the march's).
        let first = two_spheres([1.0, 2.0, 0.0], [3.0, 0.0, 0.0], 0.5);
        let slack = Prepared::new(&first, &first.settings, Culling::Exact, true).slack;
        let scene = two_spheres([1.0, 2.0, 0.0], [3.0 - slack / 2.0, 0.0, 0.0], 0.5);
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        assert_eq!(prepared.slack, slack, "the same slack");
        let rays = from_origin(DVec3::X);
        let c = &mut Candidates::default();
        Exact { scene: &prepared }.begin(&rays, 0.0, c);
        for (t, nearest) in [(0.0, 0.0), (1.0, 1.0)] {
            assert_eq!(step_agrees(&prepared, &rays, t, c).1, nearest, "t = {t}");
        }
    }

    /// A packet that passes within the margin of nothing (rays away from
    /// the only sphere) starts with no candidates and no lead: its first
    /// step finds the sphere through the hierarchy, and every step's
    /// distance and object are those of every object.
    #[test]
    fn a_packet_with_no_candidates_finds_the_scene_through_the_hierarchy() {
        let scene = super::super::test_scene(r#"{"kind": "sphere", "position": [5, 0, 0], "params": {"radius": 0.5}}"#);
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let rays = from_origin(-DVec3::X);
        let c = &mut Candidates::default();
        Exact { scene: &prepared }.begin(&rays, 0.0, c);
        assert!(c.list.is_empty(), "no candidates");
        for t in [0.0, 1.0, 2.0] {
            step_agrees(&prepared, &rays, t, c);
        }
    }

    /// Outside its span a candidate is more than the margin from the ray,
    /// so it may be skipped there while the distance so far is below the
    /// margin less the slack, and only then. Here the distance so far (of
    /// `a`, evaluated first) and that of the candidate `b` are both within
    /// one slack above the margin, with `b` the nearer, both passed by: `b`
    /// must be evaluated, and the step's distance and object are those of
    /// every object.
    #[test]
    fn a_candidate_passed_by_is_evaluated_when_the_distance_so_far_is_near_the_margin() {
        // The margin and slack depend on the objects only through their
        // bounding radii and the scene's extent (here the camera's and the
        // march's): a first scene of two spheres of radius 0.5 gives them.
        let first = two_spheres([0.0, 0.0, 5.0], [0.0, 0.0, 6.0], 0.5);
        let settings = first.settings.clone();
        let prepared = Prepared::new(&first, &settings, Culling::Exact, true);
        let (margin, slack) = (prepared.exact_margin, prepared.slack);
        // Along x from the origin, `b` at x = 10 passed within its margin
        // (a candidate), and the probe past it, where `b` is margin +
        // slack / 2 away: outside its span.
        let (r, h) = (0.5, 0.5 + margin / 2.0);
        let past = |d: f64| ((r + margin + d).powi(2) - h * h).sqrt();
        let t = 10.0 + past(slack / 2.0);
        // `a` on the other side of the ray, met earlier (first in the list),
        // margin + 3/4 slack from the probe.
        let a = t - past(0.75 * slack);
        let scene = two_spheres([a, -h, 0.0], [10.0, h, 0.0], r);
        let prepared = Prepared::new(&scene, &settings, Culling::Exact, true);
        assert_eq!((prepared.exact_margin, prepared.slack), (margin, slack), "the same margin and slack");
        let rays = from_origin(DVec3::X);
        let c = &mut Candidates::default();
        Exact { scene: &prepared }.begin(&rays, 0.0, c);
        let order: Vec<u32> = c.list.iter().map(|cand| cand.object).collect();
        assert_eq!(order, [0, 1], "both spheres are candidates, a first");
        assert!(c.list.iter().all(|cand| cand.span.leave.wide() < t), "the probe is past both spans");
        // The step is every object's, to the bit:
        let (best, nearest) = step_agrees(&prepared, &rays, t, c);
        assert_eq!(nearest, 1.0, "b is the nearer");
        assert!((best - margin - slack / 2.0).abs() < 1e-9 * margin, "b is margin + slack / 2 away: {best}");
    }

    /// A span is closed: a packet whose rays are all at its entry is inside
    /// it. Rays that start within the margin of two spheres enter both spans
    /// at t = 0, where the first step is (first = last = 0). `a`, 0.8 away,
    /// is evaluated first (equal entries go in object order) and `b`, 0.6
    /// away, then: the distance so far is below `exact_reach`, so only the
    /// span keeps `b` from being skipped, and the step is `b`'s.
    #[test]
    fn a_candidate_is_evaluated_at_its_spans_entry() {
        let scene = two_spheres([0.0, 1.3, 0.0], [0.0, -1.1, 0.0], 0.5);
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        assert!(prepared.exact_margin - prepared.slack > 0.8, "both within the margin: {}", prepared.exact_margin);
        let rays = from_origin(DVec3::X);
        let c = &mut Candidates::default();
        Exact { scene: &prepared }.begin(&rays, 0.0, c);
        let order: Vec<u32> = c.list.iter().map(|cand| cand.object).collect();
        assert_eq!(order, [0, 1], "both spheres are candidates, a first");
        assert!(c.list.iter().all(|cand| cand.span.enter.wide() == 0.0), "both spans begin at the origin");
        let (best, nearest) = step_agrees(&prepared, &rays, 0.0, c);
        assert_eq!(nearest, 1.0, "b is the nearer");
        assert!((best - 0.6).abs() < 1e-12, "b is 0.6 away: {best}");
    }
}
