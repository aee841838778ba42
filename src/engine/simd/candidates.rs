//! The candidates of a packet's march: the objects whose bounds some of its
//! rays come near, chosen once per march ([`Prepared::fill`]) and read at
//! every step by the culling strategies, with what exact culling learns of
//! each along the way ([`Record`]).

use super::bounds::{Bound, Slabs, Span, inlined, segment_box};
use super::{MAX_LANES, Prepared};
use crate::integrator::Rays;
use crate::real::Packet;

/// An object a packet evaluates, and where along its rays it can matter.
#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub(super) span: Span,
    pub(super) object: u32,
    /// Whether its SDF changes no faster than the point moves (all but the
    /// Mandelbulb's estimator): exact culling then keeps a record of it.
    pub(super) lipschitz: bool,
    /// For a plane with bounded steps in a scene of many planes (a
    /// [`PlaneTree`](crate::planes::PlaneTree)), where its lanes' entries are in
    /// [`Candidates::entries`] (`NO_ENTRIES` for none).
    pub(super) entries: u32,
    /// For a plane with bounded steps, that a step toward it is its length
    /// along each ray (see [`Bounded`](super::bounded::Bounded)).
    pub(super) along: bool,
}

pub(super) const NO_ENTRIES: u32 = u32::MAX;

/// The objects a packet of rays evaluates, by `span.enter`: scratch space
/// reused from march to march (one per thread), so that the render loop
/// allocates nothing once it runs.
#[derive(Default)]
pub(crate) struct Candidates {
    pub(super) list: Vec<Candidate>,
    /// Per candidate plane (with bounded steps), the t at which each lane
    /// comes within the margin of it (+∞ for lanes that do not).
    pub(super) entries: Vec<[f64; MAX_LANES]>,
    /// For exact culling, one per candidate (see
    /// [`Exact`](super::exact::Exact)).
    pub(super) records: Vec<Record>,
    /// `records[i].line`, side by side, for a quick first pass.
    pub(super) lines: Vec<Line>,
    /// `stamp[object] == march` for the candidates of the current march.
    pub(super) stamp: Vec<u32>,
    pub(super) march: u32,
    /// Per lane, t plus a lower bound of the distance to every object that
    /// is not a candidate, from the last search through the hierarchy.
    pub(super) rest: [f64; MAX_LANES],
    /// A lower bound of the distance from every point of the packet's
    /// segments to every plane that is not a candidate (+∞ for none), so
    /// that a search skips the planes (one by one, they took most of a
    /// render at 100,000 objects).
    pub(super) planes_beyond: f64,
    /// Per lane, the index in `list` of the nearest candidate at the last
    /// step (−1 for none).
    pub(super) leads: [f64; MAX_LANES],
    /// Steps of the current march so far.
    pub(super) step: u32,
}

/// What exact culling knows of a candidate during a march: per lane, a
/// line in t below its distance for the rest of the march,
/// `distance(t) ≥ base + slope · t`. Three kinds of line:
/// - after an evaluation, `d − (t − t₀)`: an SDF changes no faster than the
///   point moves;
/// - for a plane, its distance itself (affine along a ray);
/// - from a ball, the tangent of the ball's distance at t₀: along a line
///   that distance is convex in t, so the tangent stays below it, and for
///   an object the ray moves past it does not fall at all.
#[derive(Clone, Copy)]
pub(super) struct Record {
    pub(super) base: [f64; MAX_LANES],
    pub(super) slope: [f64; MAX_LANES],
    /// One line below every active lane's, for the scalar first pass.
    pub(super) line: Line,
    /// The step it was last evaluated at.
    pub(super) step: u32,
}

/// A lower bound `low + slope · (t − since)` of the distance on every lane
/// (t ≥ `since`, the least t of the lanes when it was made).
#[derive(Clone, Copy)]
pub(super) struct Line {
    pub(super) low: f64,
    pub(super) slope: f64,
    pub(super) since: f64,
}

impl Line {
    /// The bound for lanes with t between `first` and `last`.
    #[inline(always)]
    pub(super) fn least(self, first: f64, last: f64) -> f64 {
        self.low + (self.slope * (first - self.since)).min(self.slope * (last - self.since))
    }
}

impl Record {
    pub(super) const UNSEEN: Record = Record {
        base: [f64::NEG_INFINITY; MAX_LANES],
        slope: [0.0; MAX_LANES],
        line: Line { low: f64::NEG_INFINITY, slope: 0.0, since: 0.0 },
        step: 0,
    };

    /// Keeps the line through `bound` at `t` with `slope`, per lane (a lower
    /// bound of the distance from `t` on).
    #[inline(always)]
    pub(super) fn keep<L: Packet>(&mut self, bound: L, slope: L, t: L, active: L::Mask) {
        let inf = L::of(f64::INFINITY);
        (bound - slope * t).store(&mut self.base);
        slope.store(&mut self.slope);
        let since = L::select(active, t, inf).min_lane();
        self.line = Line {
            low: L::select(active, bound + slope * (L::of(since) - t), inf).min_lane(),
            slope: L::select(active, slope, inf).min_lane(),
            since,
        };
    }

    /// The lower bound of the distance of lanes at `t`.
    #[inline(always)]
    pub(super) fn at<L: Packet>(&self, t: L) -> L {
        L::load(&self.base) + L::load(&self.slope) * t
    }
}

impl Candidates {
    /// Starts the exact-culling records of a march over `objects` objects,
    /// once `list` holds its candidates.
    pub(super) fn start(&mut self, objects: usize) {
        self.records.clear();
        self.records.resize(self.list.len(), Record::UNSEEN);
        self.lines.clear();
        self.lines.resize(self.list.len(), Record::UNSEEN.line);
        if self.stamp.len() != objects || self.march == u32::MAX {
            self.stamp.clear();
            self.stamp.resize(objects, 0);
            self.march = 0;
        }
        self.march += 1;
        for c in &self.list {
            self.stamp[c.object as usize] = self.march;
        }
        self.rest = [f64::NEG_INFINITY; MAX_LANES];
        self.leads = [-1.0; MAX_LANES];
        self.step = 0;
    }

    /// Makes `cand` a candidate for the rest of the march, with nothing
    /// known of it yet.
    pub(super) fn promote(&mut self, cand: Candidate) {
        self.stamp[cand.object as usize] = self.march;
        self.list.push(cand);
        self.records.push(Record::UNSEEN);
        self.lines.push(Record::UNSEEN.line);
    }

    /// Forgets every lower bound in t: they hold only for t at or after
    /// the point they were made at, and a relaxed step that overshot sends
    /// its lanes back.
    pub(super) fn rewind(&mut self) {
        self.records.fill(Record::UNSEEN);
        self.lines.fill(Record::UNSEEN.line);
        self.rest = [f64::NEG_INFINITY; MAX_LANES];
    }

    pub(super) fn is_candidate(&self, object: u32) -> bool {
        self.stamp[object as usize] == self.march
    }
}

thread_local! {
    pub(super) static CANDIDATES: std::cell::RefCell<Candidates> = std::cell::RefCell::default();
}

impl Prepared {
    /// Chooses the candidates of a packet's march: every object (`cull`
    /// `None`), or those whose bound some ray of `rays` passes within the
    /// margin `cull` of, in the order a step evaluates them. `with_entries`:
    /// keep each lane's entry of every candidate plane (bounded steps in a
    /// scene of many planes). `along`: steps toward candidate planes are
    /// their lengths along the rays ([`Candidate::along`]; never when every
    /// object is a candidate). `most`: stops once more than this many are
    /// chosen through the hierarchy, and returns whether it chose them all
    /// (every object, with no `cull`).
    #[inline(always)]
    pub(super) fn fill<L: Packet>(
        &self,
        rays: &Rays<L>,
        cull: Option<f64>,
        with_entries: bool,
        along: bool,
        most: usize,
        c: &mut Candidates,
    ) -> bool {
        c.list.clear();
        c.entries.clear();
        let mut planes_beyond = f64::INFINITY;
        match cull {
            None => c.list.extend((0..self.objects.len() as u32).map(|object| Candidate {
                entries: NO_ENTRIES,
                span: Span::ALWAYS,
                object,
                lipschitz: self.lipschitz[object as usize],
                along: false,
            })),
            Some(margin) => {
                let chosen = std::cell::Cell::new(0);
                let mut consider = inlined(
                    #[inline(always)]
                    |object: u32| {
                        let bound = &self.bounds[object as usize];
                        let Some((span, enter)) = bound.span(rays, margin) else { return false };
                        let mut entries = NO_ENTRIES;
                        // Only with many planes: the load and compare cost
                        // bench96 and scene0 5% (tools/ab-render, 0.94x and
                        // 0.95x) and saved them little.
                        if with_entries && bound.is_plane() {
                            entries = c.entries.len() as u32;
                            let mut lanes = [f64::INFINITY; MAX_LANES];
                            enter.store(&mut lanes);
                            c.entries.push(lanes);
                        }
                        let lipschitz = self.lipschitz[object as usize];
                        let along = along && bound.is_plane();
                        c.list.push(Candidate { span, object, lipschitz, entries, along });
                        chosen.set(chosen.get() + 1);
                        true
                    },
                );
                // Planes are unbounded: each is tested, first in scalar
                // arithmetic against a box around the packet's segments
                // (many planes, through their tree).
                let segments = segment_box(rays);
                let centre = (segments.lo + segments.hi) * 0.5;
                let half = (segments.hi - segments.lo) * 0.5;
                let mut plane = inlined(
                    #[inline(always)]
                    |beyond: &mut f64, object: u32| {
                        if let Bound::HalfSpace(h) = self.bounds[object as usize] {
                            // The lowest point of the box above the plane's
                            // slab: no ray comes near the plane.
                            let lowest = h.normal.dot(centre) - h.normal.abs().dot(half) - h.offset;
                            if lowest > margin {
                                *beyond = beyond.min(lowest);
                                return;
                            }
                        }
                        if !consider(object) {
                            // No ray passes within the margin of it.
                            *beyond = beyond.min(margin);
                        }
                    },
                );
                match &self.planes {
                    None => {
                        for &object in &self.unbounded {
                            plane(&mut planes_beyond, object);
                        }
                    }
                    // Many planes: groups whose bound is above the margin
                    // over all the box are skipped whole (the candidates
                    // are those of the test one by one).
                    Some(tree) => tree.visit(
                        &mut planes_beyond,
                        #[inline(always)]
                        |beyond, group| {
                            let lowest = group.lowest_in(centre, half);
                            if lowest > margin {
                                *beyond = beyond.min(lowest);
                            }
                            lowest <= margin
                        },
                        plane,
                    ),
                }
                let slabs = Slabs::new(rays);
                self.bvh.visit(
                    #[inline(always)]
                    |b| chosen.get() <= most && slabs.reach(rays, b, margin),
                    // Inlined, like every closure of a kernel: left out of
                    // line, the bound tests of the balls ran without the
                    // kernel's vector instructions (`perf`: 7% of scene0).
                    #[inline(always)]
                    |object| {
                        consider(object);
                    },
                );
                if chosen.get() > most {
                    c.planes_beyond = planes_beyond;
                    return false;
                }
                // Nearest entry first: a step evaluates the list up to the
                // first object it cannot reach. Equal entries (rays that
                // start inside several bounds) go in object order, so the
                // list, and with it the image, does not depend on the order
                // the hierarchy visits its leaves in.
                c.list.sort_unstable_by(|a, b| {
                    a.span.enter.wide().total_cmp(&b.span.enter.wide()).then(a.object.cmp(&b.object))
                });
            }
        }
        c.planes_beyond = planes_beyond;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Culling;
    use crate::simd::Lanes;
    use crate::vector::Vec3;
    use glam::DVec3;

    type L4 = Lanes<f64, 4>;

    /// The least of the line over [first, last]: at `first` when it rises,
    /// at `last` when it falls.
    #[test]
    fn a_lines_least_value_is_at_the_end_it_falls_toward() {
        let falling = Line { low: 1.0, slope: -1.0, since: 1.0 };
        assert_eq!(falling.least(3.0, 5.0), -3.0);
        let rising = Line { low: 1.0, slope: 0.5, since: 1.0 };
        assert_eq!(rising.least(3.0, 5.0), 2.0);
    }

    /// A record keeps, per lane, the line through (t, bound) with its slope;
    /// its scalar line starts at the least active t and lies below every
    /// active lane's line from there on.
    #[test]
    fn a_record_keeps_each_lanes_line_and_one_below_them_all() {
        let mut r = Record::UNSEEN;
        let bound = L4::from_fn(|i| [4.0, 3.0, 10.0, -50.0][i]);
        let slope = L4::from_fn(|i| [-1.0, 0.25, -2.0, -9.0][i]);
        let t = L4::from_fn(|i| [1.0, 2.0, 3.0, 0.0][i]);
        r.keep(bound, slope, t, L4::mask_from_fn(|i| i < 3));
        assert_eq!(r.base[..4], [5.0, 2.5, 16.0, -50.0]);
        assert_eq!(r.slope[..4], [-1.0, 0.25, -2.0, -9.0]);
        // From t = 1: the lanes' lines there are 4, 2.75 and 14; the least
        // slope is −2 (lane 3 is off).
        assert_eq!((r.line.low, r.line.slope, r.line.since), (2.75, -2.0, 1.0));
        let at = r.at(L4::from_fn(|i| [2.0, 4.0, 5.0, 1.0][i]));
        assert_eq!(at.0, [3.0, 3.5, 6.0, -59.0]);
    }

    /// `start` marks the list's objects as this march's candidates (and
    /// only them: a new march forgets the last one's), `promote` adds one,
    /// `rewind` forgets every lower bound but keeps the candidates.
    #[test]
    fn a_march_starts_promotes_and_rewinds_its_candidates() {
        let cand =
            |object| Candidate { span: Span::ALWAYS, object, lipschitz: true, entries: NO_ENTRIES, along: false };
        let mut c = Candidates { list: vec![cand(2), cand(5)], ..Default::default() };
        c.start(8);
        assert_eq!((c.records.len(), c.lines.len(), c.stamp.len()), (2, 2, 8));
        assert_eq!((0..8).filter(|&o| c.is_candidate(o)).collect::<Vec<_>>(), [2, 5]);
        assert_eq!((c.rest[0], c.leads[0], c.step), (f64::NEG_INFINITY, -1.0, 0));
        c.promote(cand(3));
        assert_eq!((0..8).filter(|&o| c.is_candidate(o)).collect::<Vec<_>>(), [2, 3, 5]);
        assert_eq!((c.list.len(), c.records.len(), c.lines.len()), (3, 3, 3));
        c.records[0].base[0] = 7.0;
        c.lines[1].low = 7.0;
        c.rest[0] = 7.0;
        c.rewind();
        assert_eq!(
            (c.records[0].base[0], c.lines[1].low, c.rest[0]),
            (f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY)
        );
        assert!(c.is_candidate(3), "rewinding keeps the candidates");
        c.leads[0] = 1.0;
        c.step = 4;
        c.list = vec![cand(1)];
        c.start(8);
        assert_eq!((0..8).filter(|&o| c.is_candidate(o)).collect::<Vec<_>>(), [1]);
        assert_eq!((c.records.len(), c.leads[0], c.step), (1, -1.0, 0));
        // When the march count wraps, or the scene changes, the stamps start over.
        c.march = u32::MAX - 1;
        c.list = vec![cand(4)];
        c.start(8);
        assert_eq!(c.march, u32::MAX);
        c.list = vec![cand(6)];
        c.start(8);
        assert_eq!(c.march, 1);
        assert_eq!((0..8).filter(|&o| c.is_candidate(o)).collect::<Vec<_>>(), [6]);
        c.list.clear();
        c.start(3);
        assert_eq!((c.stamp.len(), c.march), (3, 1));
    }

    /// Spheres 0 (x = 10) and 1 (x = 5, 0.5 off the axis), sphere 2 far
    /// above, the floor y = −1 (3) and a plane far below (4); rays from the
    /// origin along x.
    fn scene_along_x() -> crate::scene::Scene {
        super::super::test_scene(
            r#"{"kind": "sphere", "position": [10, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [5, 0.5, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [0, 20, 0], "params": {"radius": 1}},
               {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -1}},
               {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -30}}"#,
        )
    }

    fn ray(d: DVec3) -> Rays<f64> {
        Rays { o: Vec3::of(DVec3::ZERO), d: Vec3::of(d.normalize()), t_max: 100.0, active: true }
    }

    fn objects(c: &Candidates) -> Vec<u32> {
        c.list.iter().map(|c| c.object).collect()
    }

    /// Without a margin every object is a candidate, always; with one, the
    /// objects the rays pass within it of, nearest entry first, and the
    /// planes left out are at least `planes_beyond` from the segments.
    #[test]
    fn candidates_are_the_objects_the_rays_come_near_by_entry() {
        let scene = scene_along_x();
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let c = &mut Candidates::default();
        assert!(prepared.fill(&ray(DVec3::X), None, true, true, 0, c));
        assert_eq!(objects(c), [0, 1, 2, 3, 4]);
        assert!(c.list.iter().all(|c| c.span.enter.wide() == 0.0 && c.span.leave.wide() == f64::INFINITY));
        assert!(c.list.iter().all(|c| c.entries == NO_ENTRIES && !c.along && c.lipschitz));
        assert_eq!(c.planes_beyond, f64::INFINITY);
        // Level with the floor 1 above it: the planes are 1 and 30 away.
        assert!(prepared.fill(&ray(DVec3::X), Some(0.5), true, true, usize::MAX, c));
        assert_eq!(objects(c), [1, 0]);
        assert_eq!(c.list[1].span.enter.wide(), 8.5);
        assert_eq!(c.planes_beyond, 1.0);
        assert!(c.entries.is_empty());
        // Falling by 1 in 50, the rays reach the floor's slab at t ≈ 25
        // (0.5 / 0.02); the segment ends ≈ 2 below the origin, 28 above the
        // other plane.
        let down = ray(DVec3::new(1.0, -0.02, 0.0));
        assert!(prepared.fill(&down, Some(0.5), false, false, usize::MAX, c));
        assert_eq!(objects(c), [1, 0, 3]);
        assert!(c.entries.is_empty() && c.list.iter().all(|c| c.entries == NO_ENTRIES && !c.along));
        assert!((c.planes_beyond - (30.0 - 100.0 * 0.02 / 1.0004f64.sqrt())).abs() < 1e-9, "{}", c.planes_beyond);
        // With entries and steps along the rays: the plane's only.
        assert!(prepared.fill(&down, Some(0.5), true, true, usize::MAX, c));
        let floor = c.list[2];
        assert_eq!((floor.entries, floor.along), (0, true));
        assert_eq!(c.entries.len(), 1);
        assert!((c.entries[0][0] - 25.0 * 1.0004f64.sqrt()).abs() < 1e-9, "{}", c.entries[0][0]);
        assert!(c.list[..2].iter().all(|c| c.entries == NO_ENTRIES && !c.along));
    }

    /// `most`: choosing stops, and the fill says it did not choose them
    /// all, once more than that many objects are chosen.
    #[test]
    fn choosing_stops_past_the_most() {
        let scene = scene_along_x();
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let c = &mut Candidates::default();
        let level = ray(DVec3::X);
        assert!(!prepared.fill(&level, Some(0.5), false, false, 1, c));
        assert!(prepared.fill(&level, Some(0.5), false, false, 2, c));
        // The floor is chosen before the hierarchy is searched.
        let down = ray(DVec3::new(1.0, -0.02, 0.0));
        assert!(!prepared.fill(&down, Some(0.5), false, false, 0, c));
        assert_eq!(objects(c), [3], "nothing chosen through the hierarchy");
        assert!(!prepared.fill(&down, Some(0.5), false, false, 2, c));
        assert!(prepared.fill(&down, Some(0.5), false, false, 3, c));
    }

    /// With more than [`PLANE_TREE_MIN`](super::super::PLANE_TREE_MIN) planes
    /// (here 40 around the origin, 3 to 57 away) the candidate planes are
    /// found through their tree, skipping groups whose bound is above the
    /// margin: the same candidates as a test of each plane, and a
    /// `planes_beyond` between the margin and the one-by-one figure (a
    /// group's bound is below its planes').
    #[test]
    fn the_plane_tree_finds_the_planes_a_test_of_each_finds() {
        let (_, scene) = super::super::planes_around(40);
        let tree = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        assert!(tree.planes.is_some(), "the planes are in a tree");
        let mut each = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        each.planes = None;
        let (c, e) = (&mut Candidates::default(), &mut Candidates::default());
        let mut chosen = 0;
        for (i, t_max) in (0..12).flat_map(|i| [(i, 2.0), (i, 10.0), (i, 40.0)]) {
            let (a, z) = (i as f64 * 1.3, 0.9 - 0.15 * i as f64);
            let d = DVec3::new((1.0 - z * z).sqrt() * a.cos(), (1.0 - z * z).sqrt() * a.sin(), z);
            let rays = Rays { t_max, ..ray(d) };
            assert!(tree.fill(&rays, Some(0.5), false, false, usize::MAX, c));
            assert!(each.fill(&rays, Some(0.5), false, false, usize::MAX, e));
            assert_eq!(objects(c), objects(e), "ray {i} to {t_max}");
            let (by_tree, by_each) = (c.planes_beyond, e.planes_beyond);
            assert!(0.5 <= by_tree && by_tree <= by_each, "ray {i} to {t_max}: {by_tree} and {by_each}");
            chosen += c.list.len();
        }
        assert!(chosen > 10, "{chosen} candidates in all");
    }

    /// Rays that start inside two bounds enter both at 0: they go in object
    /// order, whatever order the hierarchy visits them in.
    #[test]
    fn equal_entries_go_in_object_order() {
        let scene = super::super::test_scene(
            r#"{"kind": "sphere", "position": [0.5, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [-0.5, 0, 0], "params": {"radius": 1}},
               {"kind": "sphere", "position": [0, 0.5, 0], "params": {"radius": 1}}"#,
        );
        let prepared = Prepared::new(&scene, &scene.settings, Culling::Exact, true);
        let c = &mut Candidates::default();
        for d in [DVec3::X, -DVec3::X, DVec3::Y, DVec3::Z] {
            assert!(prepared.fill(&ray(d), Some(0.5), false, false, usize::MAX, c));
            assert_eq!(objects(c), [0, 1, 2], "along {d}");
        }
    }
}
