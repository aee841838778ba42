//! The `simd` engine: SIMD across rays.
//!
//! Rays travel in packets of `L::LANES` pixels, a tile as square as the lane
//! count allows (see [`isa::tile_shape`]); a step evaluates each candidate
//! object's SDF once for all lanes (the generic SDF code, instantiated for
//! [`Lanes`](crate::simd::Lanes)). With culling, the candidates are the
//! objects some ray of the packet reaches (found through a bounding volume
//! hierarchy), and a step stops at the first one it cannot reach. Shadow and
//! reflection rays are packets too: reflections are followed iteratively
//! with a per-lane throughput, which is the recursion of `docs/shading.md`
//! unrolled. Lanes that are done (hit, missed, or padding past the image
//! edge) are masked off; a packet steps while any lane is active.
//!
//! Per lane, the arithmetic is that of the scalar engines, so images agree
//! with `baseline` to rounding (and exactly where no tie or summation order
//! differs).

use super::{Culling, Engine, Job, Precision, render_by_bands};
use crate::bvh::{Aabb, Bvh};
use crate::camera::Camera;
use crate::film::{Image, Pixel};
use crate::instance::Instance;
use crate::integrator::OFFSET_EPSILONS;
use crate::planes::{HalfSpace, PlaneTree};
use crate::real::{Constant, Mask};
use crate::scene::{Material, Scene};
use crate::sdf::{Mandelbulb, Shape};
use crate::settings::{Settings, Shadows};
use crate::shading;
use crate::simd::{Isa, Packet, isa};
use crate::stats::Counters;
use crate::stepping::{Stepper, Stepping};
use crate::vector::Vec3;
use glam::DVec3;

pub struct Simd;

impl Engine for Simd {
    fn name(&self) -> &'static str {
        "simd"
    }

    fn summary(&self) -> &'static str {
        "packets of rays on SIMD lanes (AVX-512, AVX2 or portable, chosen at run time)"
    }

    fn culls(&self) -> bool {
        true
    }

    fn render(&self, job: &Job) -> (Image, Counters) {
        render_with(job, Isa::choose())
    }
}

/// How the `simd` engine's default culling treats a scene's planes (for
/// `sphere info`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlaneCulling {
    /// Planes in the scene.
    pub planes: usize,
    /// Whether they go into a [`PlaneTree`] (more than [`PLANE_TREE_MIN`]).
    pub tree: bool,
    /// Planes around the camera that end packets' segments
    /// ([`crate::planes::walls`]).
    pub walls: usize,
}

/// What [`PlaneCulling`] the renderer would use for `scene`: read from a
/// tracer built as a render builds it.
pub fn plane_culling(scene: &Scene) -> PlaneCulling {
    let tracer = PacketTracer::new(scene, &scene.settings, Culling::DEFAULT, true);
    PlaneCulling { planes: tracer.unbounded.len(), tree: tracer.planes.is_some(), walls: tracer.walls.len() }
}

/// Renders with the lanes of `isa`, one band of packet tiles per task.
pub(crate) fn render_with(job: &Job, isa: Isa) -> (Image, Counters) {
    let tracer = PacketTracer::new(job.scene, job.settings, job.culling, job.specialize);
    let (f32s, f64s) = isa.lanes();
    let lanes = if job.precision == Precision::F32 { f32s } else { f64s };
    let (_, band) = isa::tile_shape(lanes);
    let width = job.settings.width as usize;
    render_by_bands(job, band as u32, |y0, out| match job.precision {
        Precision::F32 => isa::band_f32(isa, &tracer, y0, width, out),
        Precision::F64 => isa::band_f64(isa, &tracer, y0, width, out),
    })
}

/// A conservative bound of one object: no point where its SDF is below the
/// hit epsilon lies outside it.
#[derive(Clone, Copy, Debug)]
enum Bound {
    /// A ball (the shape's bounding radius around its position; a
    /// rotation about the position keeps it).
    Ball { center: DVec3, radius: f64 },
    /// A plane's positive side ends at `normal · p = offset` (world space).
    HalfSpace { normal: DVec3, offset: f64 },
}

impl Bound {
    fn is_plane(&self) -> bool {
        matches!(self, Bound::HalfSpace { .. })
    }

    fn of(inst: &Instance<Shape>) -> Bound {
        match (&inst.shape, inst.shape.bounding_radius()) {
            (Shape::Plane(plane), _) => {
                // sdf(p) = n · M(p − c) − h = (Mᵀn) · p − ((Mᵀn) · c + h)
                let normal = inst.to_local.map_or(plane.normal, |m| m.transpose() * plane.normal);
                Bound::HalfSpace { normal, offset: normal.dot(inst.position) + plane.displacement }
            }
            // Outside its ball (plus a margin) the Mandelbulb's distance is
            // the distance to that ball; inside, the estimator.
            (Shape::Mandelbulb(_), Some(r)) => {
                Bound::Ball { center: inst.position, radius: r + Mandelbulb::BOUND_MARGIN }
            }
            (_, Some(r)) => Bound::Ball { center: inst.position, radius: r },
            (_, None) => unreachable!("only planes are unbounded"),
        }
    }

    /// Where the active rays of the packet can come within `margin` of
    /// this bound: from `enter` (the earliest t of any ray) to `leave` (the
    /// latest), or `None` if none does before its `t_max`. A ray at a t
    /// outside that stretch is outside the bound, and its next step cannot
    /// cross into it if it ends before `enter`.
    #[inline(always)]
    fn span<L: Packet>(&self, rays: &Rays<L>, margin: f64) -> Option<(Span, L)> {
        let Rays { o, d, t_max, active } = *rays;
        let (zero, inf) = (L::of(0.0), L::of(f64::INFINITY));
        // Which rays reach the bound is decided first, without a square
        // root or a division: most bounds a packet is tested against it
        // does not reach.
        let (enter, leave, reached) = match *self {
            Bound::Ball { center, radius } => {
                let r2 = L::of((radius + margin) * (radius + margin));
                let oc = Vec3::<L>::of(center) - o;
                // Distance along the ray to the closest approach, and the
                // squared distance there (a cross product: no cancellation).
                let b = oc.dot(d);
                let disc = r2 - oc.cross(d).length_squared();
                // The line passes the ball (disc ≥ 0), the exit b + √disc is
                // ahead (b ≥ 0, or the origin is inside: b² ≤ disc) and the
                // entry b − √disc comes before t_max.
                let late = b - t_max;
                let reached =
                    active & disc.ge(zero) & (b.ge(zero) | b.sq().le(disc)) & (late.le(zero) | late.sq().le(disc));
                if !reached.any() {
                    return None;
                }
                let half = L::select(disc.gt(zero), disc, zero).sqrt();
                ((b - half).max(zero), b + half, reached)
            }
            Bound::HalfSpace { normal, offset } => {
                let n = Vec3::<L>::of(normal);
                let above = o.dot(n) - L::of(offset + margin);
                let approach = -d.dot(n);
                let inside = above.lt(zero);
                let toward = approach.gt(zero);
                let reached = active & (inside | (toward & above.le(approach * t_max)));
                if !reached.any() {
                    return None;
                }
                // Rays inside the slab leave it when they rise past its top;
                // rays above enter it at above / approach.
                let rising = approach.lt(zero);
                let leave = L::select(inside & rising, above / approach, inf);
                let enter =
                    L::select(inside, zero, L::select(toward, above / L::select(toward, approach, L::of(1.0)), inf));
                (enter, leave, reached)
            }
        };
        // Lane values: exact in the packet's precision.
        let enter = L::select(reached, enter, inf);
        Some((
            Span {
                enter: Constant::new(enter.min_lane()),
                leave: Constant::new(L::select(reached, leave, -inf).max_lane()),
            },
            enter,
        ))
    }
}

/// `f` itself: lets a closure bound to a name carry `#[inline(always)]`
/// (stable Rust takes attributes on closures only as arguments). Kernels
/// need it: a closure that is not inlined is compiled without the kernel's
/// target features.
#[inline(always)]
fn inlined<F>(f: F) -> F {
    f
}

/// Whether some active lane at `p` is within `best` (plus `slack`) of the
/// box: a ball inside it may be nearer than `best`.
#[inline(always)]
fn box_may_be_nearer<L: Packet>(b: &Aabb, p: Vec3<L>, best: L, slack: f64, active: L::Mask) -> bool {
    let e = Vec3::new(outside(b.lo.x, b.hi.x, p.x), outside(b.lo.y, b.hi.y, p.y), outside(b.lo.z, b.hi.z, p.z));
    let r = best.max(L::of(0.0)) + L::of(slack);
    (active & e.length_squared().le(r * r)).any()
}

/// How far `x` lies outside `[lo, hi]` (0 inside).
#[inline(always)]
fn outside<L: Packet>(lo: f64, hi: f64, x: L) -> L {
    (L::of(lo) - x).max(x - L::of(hi)).max(L::of(0.0))
}

/// The nearest of the objects offered so far, per lane.
#[derive(Clone, Copy)]
struct Nearest<L: Packet> {
    best: L,
    id: L,
    /// Where the nearest is in the candidate list (exact culling).
    slot: L,
    evaluated: u32,
}

impl<L: Packet> Nearest<L> {
    #[inline(always)]
    fn new() -> Self {
        Nearest { best: L::of(f64::INFINITY), id: L::of(-1.0), slot: L::of(-1.0), evaluated: 0 }
    }

    /// Takes `d`, the distance to `object`, where it is nearer; of equal
    /// distances the lower object index wins, as in scene order, so that
    /// the order objects are offered in does not change the id.
    #[inline(always)]
    fn offer(&mut self, object: u32, slot: usize, d: L) {
        let index = L::of(object as f64);
        let nearer = d.lt(self.best) | (d.le(self.best) & index.lt(self.id));
        self.best = L::select(nearer, d, self.best);
        self.id = L::select(nearer, index, self.id);
        self.slot = L::select(nearer, L::of(slot as f64), self.slot);
        self.evaluated += 1;
    }
}

/// A box around the active rays of a packet from their origins to their
/// `t_max` (which must be finite; the margin of the tests that use it
/// covers the rounding of the end points).
#[inline(always)]
fn segment_box<L: Packet>(rays: &Rays<L>) -> Aabb {
    let Rays { o, d, t_max, active } = *rays;
    let end = o + d * t_max;
    let (inf, ninf) = (L::of(f64::INFINITY), L::of(f64::NEG_INFINITY));
    let low = |a: L, b: L| L::select(active, a.min(b), inf).min_lane();
    let high = |a: L, b: L| L::select(active, a.max(b), ninf).max_lane();
    Aabb {
        lo: DVec3::new(low(o.x, end.x), low(o.y, end.y), low(o.z, end.z)),
        hi: DVec3::new(high(o.x, end.x), high(o.y, end.y), high(o.z, end.z)),
    }
}

/// A packet's rays prepared for box tests: reciprocal directions, with
/// zero components replaced by a tiny number of the same sign (so that no
/// 0 · ∞ appears; the box is then crossed over an enormous t, as it should).
struct Slabs<L: Packet> {
    inv: Vec3<L>,
}

impl<L: Packet> Slabs<L> {
    #[inline(always)]
    fn new(rays: &Rays<L>) -> Self {
        let (zero, tiny) = (L::of(0.0), L::of(1e-20));
        let safe = inlined(
            #[inline(always)]
            |x: L| L::select(x.abs().lt(tiny), L::select(x.lt(zero), -tiny, tiny), x),
        );
        let one = L::of(1.0);
        Slabs { inv: Vec3::new(one / safe(rays.d.x), one / safe(rays.d.y), one / safe(rays.d.z)) }
    }

    /// Whether some active ray passes within `margin` of the box before its
    /// `t_max` (the slab test; every ray of a face's margin crosses the
    /// inflated slab over a t interval at least `margin` longer at each
    /// end, far beyond the rounding of the test).
    #[inline(always)]
    fn reach(&self, rays: &Rays<L>, b: &Aabb, margin: f64) -> bool {
        let m = DVec3::splat(margin);
        let t1 = (Vec3::<L>::of(b.lo - m) - rays.o).mul_elem(self.inv);
        let t2 = (Vec3::<L>::of(b.hi + m) - rays.o).mul_elem(self.inv);
        let near = t1.x.min(t2.x).max(t1.y.min(t2.y)).max(t1.z.min(t2.z));
        let far = t1.x.max(t2.x).min(t1.y.max(t2.y)).min(t1.z.max(t2.z));
        (rays.active & near.le(far) & far.ge(L::of(0.0)) & near.le(rays.t_max)).any()
    }
}

/// The stretch of t over which some ray of a packet is within an object's
/// bound (kept in both precisions: the march compares them with its
/// lanes at every step).
#[derive(Clone, Copy, Debug)]
struct Span {
    enter: Constant,
    leave: Constant,
}

impl Span {
    const ALWAYS: Span = Span { enter: Constant::new(0.0), leave: Constant::new(f64::INFINITY) };
}

/// A packet of rays to cull against: origins, unit directions, how far each
/// may go, and which lanes are live.
#[derive(Clone, Copy)]
struct Rays<L: Packet> {
    o: Vec3<L>,
    d: Vec3<L>,
    t_max: L,
    active: L::Mask,
}

/// An object a packet evaluates, and where along its rays it can matter.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    span: Span,
    object: u32,
    /// Whether its SDF changes no faster than the point moves (all but the
    /// Mandelbulb's estimator): exact culling then keeps a record of it.
    lipschitz: bool,
    /// For a plane with bounded steps in a scene of many planes (a
    /// [`PlaneTree`]), where its lanes' entries are in
    /// [`Candidates::entries`] (`NO_ENTRIES` for none).
    entries: u32,
}

const NO_ENTRIES: u32 = u32::MAX;

/// The objects a packet of rays evaluates, by `span.enter`: scratch space
/// reused from march to march (one per thread), so that the render loop
/// allocates nothing once it runs.
#[derive(Default)]
struct Candidates {
    list: Vec<Candidate>,
    /// Per candidate plane (with bounded steps), the t at which each lane
    /// comes within the margin of it (+∞ for lanes that do not).
    entries: Vec<[f64; MAX_LANES]>,
    /// For exact culling, one per candidate (see
    /// [`PacketTracer::nearest_exact`]).
    records: Vec<Record>,
    /// `records[i].line`, side by side, for a quick first pass.
    lines: Vec<Line>,
    /// `stamp[object] == march` for the candidates of the current march.
    stamp: Vec<u32>,
    march: u32,
    /// Per lane, t plus a lower bound of the distance to every object that
    /// is not a candidate, from the last search through the hierarchy.
    rest: [f64; MAX_LANES],
    /// A lower bound of the distance from every point of the packet's
    /// segments to every plane that is not a candidate (+∞ for none), so
    /// that a search skips the planes (one by one, they took most of a
    /// render at 100,000 objects).
    planes_beyond: f64,
    /// Per lane, the index in `list` of the nearest candidate at the last
    /// step (−1 for none).
    leads: [f64; MAX_LANES],
    /// Steps of the current march so far.
    step: u32,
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
struct Record {
    base: [f64; MAX_LANES],
    slope: [f64; MAX_LANES],
    /// One line below every active lane's, for the scalar first pass.
    line: Line,
    /// The step it was last evaluated at.
    step: u32,
}

/// A lower bound `low + slope · (t − since)` of the distance on every lane
/// (t ≥ `since`, the least t of the lanes when it was made).
#[derive(Clone, Copy)]
struct Line {
    low: f64,
    slope: f64,
    since: f64,
}

impl Line {
    /// The bound for lanes with t between `first` and `last`.
    #[inline(always)]
    fn least(self, first: f64, last: f64) -> f64 {
        self.low + (self.slope * (first - self.since)).min(self.slope * (last - self.since))
    }
}

impl Record {
    const UNSEEN: Record = Record {
        base: [f64::NEG_INFINITY; MAX_LANES],
        slope: [0.0; MAX_LANES],
        line: Line { low: f64::NEG_INFINITY, slope: 0.0, since: 0.0 },
        step: 0,
    };

    /// Keeps the line through `bound` at `t` with `slope`, per lane (a lower
    /// bound of the distance from `t` on).
    #[inline(always)]
    fn keep<L: Packet>(&mut self, bound: L, slope: L, t: L, active: L::Mask) {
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
    fn at<L: Packet>(&self, t: L) -> L {
        L::load(&self.base) + L::load(&self.slope) * t
    }
}

/// The widest packet (16 f32 lanes of AVX-512).
const MAX_LANES: usize = 16;

/// Most planes that packets test one by one for candidates; more go into
/// a [`PlaneTree`].
const PLANE_TREE_MIN: usize = 32;

/// Most planes a packet clips its segments by ([`PacketTracer::walled`]).
const WALLS: usize = 32;

impl Candidates {
    /// Starts the exact-culling records of a march over `objects` objects,
    /// once `list` holds its candidates.
    fn start(&mut self, objects: usize) {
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
    fn promote(&mut self, cand: Candidate) {
        self.stamp[cand.object as usize] = self.march;
        self.list.push(cand);
        self.records.push(Record::UNSEEN);
        self.lines.push(Record::UNSEEN.line);
    }

    /// Forgets every lower bound in t: they hold only for t at or after
    /// the point they were made at, and a relaxed step that overshot sends
    /// its lanes back.
    fn rewind(&mut self) {
        self.records.fill(Record::UNSEEN);
        self.lines.fill(Record::UNSEEN.line);
        self.rest = [f64::NEG_INFINITY; MAX_LANES];
    }

    fn is_candidate(&self, object: u32) -> bool {
        self.stamp[object as usize] == self.march
    }
}
thread_local! {
    static CANDIDATES: std::cell::RefCell<Candidates> = std::cell::RefCell::default();
}

/// How a packet march ended, per lane.
struct March<L: Packet> {
    t: L,
    id: L,
    hit: L::Mask,
    at_limit: L::Mask,
}

pub(crate) struct PacketTracer<'a> {
    settings: &'a Settings,
    /// All objects by index (specialized: with the rotation skipped where it
    /// is the identity), and their bounds.
    objects: Vec<Instance<Shape>>,
    bounds: Vec<Bound>,
    /// Per object, whether its SDF is 1-Lipschitz (see [`Candidate`]).
    lipschitz: Vec<bool>,
    /// Per object, its world-frame gradient where that is constant (planes:
    /// [`Instance::constant_gradient`]), found once per render.
    gradients: Vec<Option<DVec3>>,
    /// Per object, whether it is convex: a ray leaving its surface outward
    /// never meets it again (see [`PacketTracer::nearest`]).
    convex: Vec<bool>,
    /// Per object, its SDF at its position (+∞ where that bounds nothing:
    /// the Mandelbulb, planes): see [`PacketTracer::upper_distance`].
    centre_distance: Vec<f64>,
    /// The objects with a ball bound, in a hierarchy of boxes; the others
    /// (planes: half-spaces) are tested one by one.
    bvh: Bvh,
    unbounded: Vec<u32>,
    /// With more than [`PLANE_TREE_MIN`] planes, the planes in groups of
    /// similar normals (see [`crate::planes`]), through which a packet
    /// finds its candidate planes.
    planes: Option<PlaneTree>,
    /// With bounded culling, up to [`WALLS`] planes around the camera (see
    /// [`crate::planes::walls`]): normal and offset. A packet's segments end
    /// where each ray first meets one of them ([`PacketTracer::walled`]).
    walls: Vec<[Constant; 4]>,
    materials: Vec<Material>,
    lights: Vec<(DVec3, DVec3)>,
    camera: Camera,
    culling: Culling,
    /// Whether to leave out what contributes nothing (see
    /// [`RenderOptions::specialize`](crate::engine::RenderOptions::specialize)).
    specialize: bool,
    /// With culling, how far from a bound a ray must pass for the object to
    /// be left out of the packet's candidates (its *margin*); `None`
    /// evaluates every object at every step.
    cull: Option<f64>,
    /// The slack added to bounds so that rounding never culls an object a
    /// ray reaches (see [`cull_margin`]).
    slack: f64,
    /// Whether steps skip the objects they cannot reach (see
    /// [`PacketTracer::nearest`]): with bounded culling, unless shadows are
    /// soft.
    bounded: bool,
    /// The step rule of camera and reflection rays, and of shadow rays (see
    /// [`Stepping::for_scene`] and [`Stepping::for_shadows`]).
    stepping: Stepping,
    shadow_stepping: Stepping,
}

impl<'a> PacketTracer<'a> {
    pub(crate) fn new(scene: &Scene, settings: &'a Settings, culling: Culling, specialize: bool) -> Self {
        let conv = settings.rotation_convention;
        let camera = Camera::new(&scene.camera, conv, settings.width, settings.height);
        let instance = if specialize { Instance::skipping_identity } else { Instance::new };
        let objects: Vec<_> = scene.objects.iter().map(|o| instance(o.shape.clone(), o, conv)).collect();
        let bounds: Vec<Bound> = objects.iter().map(Bound::of).collect();
        let mut balls = Vec::new();
        let mut unbounded = Vec::new();
        for (i, b) in bounds.iter().enumerate() {
            match *b {
                Bound::Ball { center, radius } => balls.push((i as u32, center, radius)),
                Bound::HalfSpace { .. } => unbounded.push(i as u32),
            }
        }
        let slack = cull_margin(scene, settings, camera.origin);
        let bounded = culling == Culling::Bounded && !matches!(settings.shadows, Shadows::Soft { .. });
        let half_spaces: Vec<HalfSpace> = unbounded
            .iter()
            .map(|&item| match bounds[item as usize] {
                Bound::HalfSpace { normal, offset } => HalfSpace { item, normal, offset },
                Bound::Ball { .. } => unreachable!("only planes are unbounded"),
            })
            .collect();
        let planes = (culling != Culling::Off && unbounded.len() > PLANE_TREE_MIN)
            .then(|| PlaneTree::build(&half_spaces, camera.origin, 0.25 * settings.max_distance));
        // Only bounded culling ends segments at walls: exact culling chooses
        // its candidates on its own path (`select`), and without culling
        // there are none to choose.
        let walls = if culling == Culling::Bounded {
            crate::planes::walls(&half_spaces, camera.origin, WALLS)
                .iter()
                .map(|h| [h.normal.x, h.normal.y, h.normal.z, h.offset].map(Constant::new))
                .collect()
        } else {
            Vec::new()
        };
        PacketTracer {
            culling,
            specialize,
            cull: match culling {
                Culling::Off => None,
                Culling::Exact => Some(slack + exact_reach(scene)),
                Culling::Bounded => Some(slack),
            },
            slack,
            bounded,
            stepping: settings.stepping.for_scene(scene),
            shadow_stepping: settings.stepping.for_scene(scene).for_shadows(settings.shadows),
            settings,
            bounds,
            lipschitz: objects.iter().map(|o| !matches!(o.shape, Shape::Mandelbulb(_))).collect(),
            gradients: objects.iter().map(Instance::constant_gradient).collect(),
            convex: objects
                .iter()
                .map(|o| {
                    matches!(
                        o.shape,
                        Shape::Sphere(_) | Shape::Plane(_) | Shape::Box(_) | Shape::Cone(_) | Shape::Octahedron(_)
                    )
                })
                .collect(),
            centre_distance: objects
                .iter()
                .map(|o| match o.shape {
                    Shape::Mandelbulb(_) | Shape::Plane(_) => f64::INFINITY,
                    _ => o.distance(Vec3::<f64>::of(o.position)),
                })
                .collect(),
            bvh: Bvh::build(&balls),
            planes,
            walls,
            unbounded,
            objects,
            materials: scene.objects.iter().map(|o| o.material.clone()).collect(),
            lights: scene.lights.iter().map(|l| (l.position, l.emission)).collect(),
            camera,
        }
    }

    /// Chooses the objects the packet `rays` evaluates from now on: those
    /// whose bound some ray passes within `reach` of.
    #[inline(always)]
    fn select<L: Packet>(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates) {
        if self.culling == Culling::Exact {
            // Exact steps evaluate whatever may be nearer, candidate or
            // not: no reach or special case is needed.
            self.fill(rays, self.cull, c);
            c.start(self.objects.len());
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
            return;
        }
        let cull = self.cull.map(|margin| margin + reach);
        let rays = &Rays { t_max: self.walled(rays), ..*rays };
        self.fill(rays, cull, c);
        let bulb = |c: &Candidate| matches!(self.objects[c.object as usize].shape, Shape::Mandelbulb(_));
        if cull.is_some() && c.list.iter().any(bulb) {
            // The Mandelbulb's estimator is not a distance: where a ray hits
            // it depends on every step before, and its normals (differences
            // of the estimator at the hit) on where exactly that is. A packet
            // that can reach one is not culled (nor are steps shortened),
            // so that it steps exactly as without culling and renders the
            // same image.
            self.fill(rays, None, c);
        }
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
    fn walled<L: Packet>(&self, rays: &Rays<L>) -> L {
        if self.walls.is_empty() {
            return rays.t_max;
        }
        let zero = L::of(0.0);
        // The nearest meeting so far, as height / approach (approach 0:
        // none), compared without dividing.
        let (mut height, mut approach) = (L::of(1.0), zero);
        let slack = L::of(self.slack);
        for w in &self.walls {
            let n = Vec3::new(L::constant(w[0]), L::constant(w[1]), L::constant(w[2]));
            let h = rays.o.dot(n) - L::constant(w[3]) + slack;
            let a = -rays.d.dot(n);
            let nearer = h.gt(zero) & a.gt(zero) & (h * approach).lt(height * a);
            height = L::select(nearer, h, height);
            approach = L::select(nearer, a, approach);
        }
        let met = rays.active & approach.gt(zero);
        let relaxation = self.stepping.relaxation.max(self.shadow_stepping.relaxation).max(1.0);
        let t = height / L::select(met, approach, L::of(1.0)) * L::of(relaxation * (1.0 + 1e-3));
        L::select(met, t.min(rays.t_max), rays.t_max)
    }

    #[inline(always)]
    fn fill<L: Packet>(&self, rays: &Rays<L>, cull: Option<f64>, c: &mut Candidates) {
        c.list.clear();
        c.entries.clear();
        let mut planes_beyond = f64::INFINITY;
        match cull {
            None => c.list.extend((0..self.objects.len() as u32).map(|object| Candidate {
                entries: NO_ENTRIES,
                span: Span::ALWAYS,
                object,
                lipschitz: self.lipschitz[object as usize],
            })),
            Some(margin) => {
                let mut consider = inlined(
                    #[inline(always)]
                    |object: u32| {
                        let bound = &self.bounds[object as usize];
                        let Some((span, enter)) = bound.span(rays, margin) else { return false };
                        let mut entries = NO_ENTRIES;
                        // Only with many planes: the load and compare cost
                        // bench96 and scene0 5% (tools/ab-render, 0.94x and
                        // 0.95x) and saved them little.
                        if self.bounded && self.planes.is_some() && bound.is_plane() {
                            entries = c.entries.len() as u32;
                            let mut lanes = [f64::INFINITY; MAX_LANES];
                            enter.store(&mut lanes);
                            c.entries.push(lanes);
                        }
                        c.list.push(Candidate { span, object, lipschitz: self.lipschitz[object as usize], entries });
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
                        if let Bound::HalfSpace { normal, offset } = self.bounds[object as usize] {
                            // The lowest point of the box above the plane's
                            // slab: no ray comes near the plane.
                            let lowest = normal.dot(centre) - normal.abs().dot(half) - offset;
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
                    |b| slabs.reach(rays, b, margin),
                    // Inlined, like every closure of a kernel: left out of
                    // line, the bound tests of the balls ran without the
                    // kernel's vector instructions (`perf`: 7% of scene0).
                    #[inline(always)]
                    |object| {
                        consider(object);
                    },
                );
                // Nearest entry first: a step evaluates the list up to the
                // first object it cannot reach.
                c.list.sort_unstable_by(|a, b| a.span.enter.wide().total_cmp(&b.span.enter.wide()));
            }
        }
        c.planes_beyond = planes_beyond;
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
    fn nearest<L: Packet>(
        &self,
        p: Vec3<L>,
        dir: Vec3<L>,
        t: L,
        active: L::Mask,
        leaving: L,
        c: &mut Candidates,
    ) -> (L, L, u32) {
        if self.culling == Culling::Exact {
            return self.nearest_exact(p, dir, t, active, c);
        }
        let bounded = self.bounded;
        let mut near = Nearest::<L>::new();
        let ninf = L::of(f64::NEG_INFINITY);
        let relaxation = self.stepping.relaxation.max(self.shadow_stepping.relaxation);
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
            let mut d = self.objects[cand.object as usize].distance(p);
            if bounded {
                // Each lane leaves the convex object it starts on (if any):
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

    /// [`nearest`](Self::nearest) with exact culling: the same distance and
    /// id as evaluating every object, from the objects that may be nearer.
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
    fn nearest_exact<L: Packet>(
        &self,
        p: Vec3<L>,
        dir: Vec3<L>,
        t: L,
        active: L::Mask,
        c: &mut Candidates,
    ) -> (L, L, u32) {
        let (inf, ninf) = (L::of(f64::INFINITY), L::of(f64::NEG_INFINITY));
        let first = L::select(active, t, inf).min_lane();
        let last = L::select(active, t, ninf).max_lane();
        let slack = L::of(self.slack);
        // Every lane is at least this far from the bounds of the objects
        // that are not candidates, and from those it is outside the span of.
        let beyond = self.cull.expect("exact culling has a margin") - self.slack;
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
                let limit = worst + self.slack;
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
                            let lipschitz = self.lipschitz[object as usize];
                            c.promote(Candidate { span: Span::ALWAYS, object, lipschitz, entries: NO_ENTRIES });
                            upper.set(upper.get().min(self.upper_distance(object, p)));
                        }
                    },
                );
                // The planes that are not candidates are at least
                // `planes_beyond` from every point of the segments.
                if planes_beyond - self.slack <= L::select(active, reach(), ninf).max_lane() {
                    for &object in &self.unbounded {
                        offer(object);
                    }
                }
                self.bvh.visit(
                    #[inline(always)]
                    |b| box_may_be_nearer(b, p, reach(), self.slack, active),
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
            if record.line.least(first, last) > worst + self.slack {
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
                let d = self.objects[cand.object as usize].distance(p);
                near.offer(cand.object, slot, d);
                record.step = step;
                if cand.lipschitz {
                    // A plane's distance is exactly its line.
                    let slope = if self.bounds[cand.object as usize].is_plane() { slope } else { L::of(-1.0) };
                    record.keep(d, slope, t, active);
                }
                worst = L::select(active, near.best, ninf).max_lane();
            }
            c.lines[slot] = record.line;
        }
        near.slot.store(&mut c.leads);
        (near.best, near.id, near.evaluated)
    }

    /// A lower bound of the distance to `object` at `p`, and its slope
    /// along `dir` (a unit vector), from the object's bound: for a ball, the
    /// distance to it less the slack (for the Mandelbulb a bound only
    /// outside the ball); for a plane, its distance less the slack, whose
    /// slope is exact.
    #[inline(always)]
    fn bound_line<L: Packet>(&self, object: u32, p: Vec3<L>, dir: Vec3<L>) -> (L, L) {
        match self.bounds[object as usize] {
            Bound::Ball { center, radius } => {
                let v = p - Vec3::of(center);
                let len = v.length();
                let zero = L::of(0.0);
                // At the centre the tangent's slope is anywhere in [−1, 1].
                let slope = L::select(len.gt(zero), v.dot(dir) / L::select(len.gt(zero), len, L::of(1.0)), L::of(-1.0));
                (len - L::of(radius + self.slack), slope.max(L::of(-1.0)).min(L::of(1.0)))
            }
            Bound::HalfSpace { normal, offset } => {
                let n = Vec3::of(normal);
                (p.dot(n) - L::of(offset + self.slack), dir.dot(n))
            }
        }
    }

    /// An upper bound of the distance to `object` at `p` (roughly: it is
    /// only used to narrow a search): for a plane its distance, otherwise
    /// the distance to its position plus the SDF there.
    #[inline(always)]
    fn upper_distance<L: Packet>(&self, object: u32, p: Vec3<L>) -> L {
        match self.bounds[object as usize] {
            Bound::Ball { center, .. } => {
                (p - Vec3::of(center)).length() + L::of(self.centre_distance[object as usize])
            }
            Bound::HalfSpace { normal, offset } => p.dot(Vec3::of(normal)) - L::of(offset),
        }
    }

    /// Whether `object` may be nearer than `best` to some active lane at `p`.
    #[inline(always)]
    fn may_be_nearer<L: Packet>(&self, object: u32, p: Vec3<L>, best: L, active: L::Mask) -> bool {
        match self.bounds[object as usize] {
            Bound::Ball { center, radius } => {
                // No square root: |p − c| ≤ R + slack + max(best, 0).
                let r = best.max(L::of(0.0)) + L::of(radius + self.slack);
                (active & (p - Vec3::of(center)).length_squared().le(r * r)).any()
            }
            Bound::HalfSpace { normal, offset } => {
                // The plane's own distance, less the slack.
                let above = p.dot(Vec3::of(normal)) - L::of(offset + self.slack);
                (active & above.le(best.max(L::of(0.0)))).any()
            }
        }
    }

    /// Sphere tracing for the active lanes; `px.steps` counts each lane's
    /// steps. (Each of these big pieces is compiled once per lane type, see
    /// [`isa::vectorized`].)
    #[inline(never)]
    fn march<L: Packet>(
        &self,
        o: Vec3<L>,
        d: Vec3<L>,
        active: L::Mask,
        leaving: L,
        px: &mut PacketCounts<L>,
    ) -> March<L> {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.march_in(o, d, active, leaving, px),
        )
    }

    #[inline(always)]
    fn march_in<L: Packet>(
        &self,
        o: Vec3<L>,
        d: Vec3<L>,
        mut active: L::Mask,
        leaving: L,
        px: &mut PacketCounts<L>,
    ) -> March<L> {
        let st = Stepper::<L>::new(&self.stepping, self.settings.epsilon);
        let max_t = L::of(self.settings.max_distance);
        let (zero, one) = (L::of(0.0), L::of(1.0));
        let c = &mut *px.candidates;
        self.select(&Rays { o, d, t_max: max_t, active }, 0.0, c);
        let mut evals = zero;
        let mut walk = st.start(o);
        let mut t = zero;
        let mut id = L::of(-1.0);
        let mut hit = L::mask_from_fn(|_| false);
        for _ in 0..self.settings.max_steps {
            if !active.any() {
                break;
            }
            let (dist, nearest, n) = self.nearest(walk.point(&st, o, d), d, t, active, leaving, c);
            px.steps += L::select(active, one, zero);
            px.counters.lane_slots += L::LANES as u64;
            evals += L::select(active, L::of(n as f64), zero);
            let step = walk.advance(&st, d, dist, max_t, active);
            hit = hit | step.hit;
            id = L::select(step.hit, nearest, id);
            active = active & !step.hit;
            px.stalls += L::select(step.stalled, one, zero);
            if step.back.any() {
                c.rewind();
            }
            t = walk.t;
            active = active & !t.gt(max_t);
        }
        px.counters.sdf_evals += evals.sum() as u64;
        March { t, id, hit, at_limit: active }
    }

    /// Unit normals (facing the rays) of each lane's hit object at `p`.
    #[inline(never)]
    fn normals<L: Packet>(&self, p: Vec3<L>, d: Vec3<L>, id: L, hit: L::Mask) -> Vec3<L> {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.normals_in(p, d, id, hit),
        )
    }

    #[inline(always)]
    fn normals_in<L: Packet>(&self, p: Vec3<L>, d: Vec3<L>, id: L, hit: L::Mask) -> Vec3<L> {
        let zero = L::of(0.0);
        let stepper = Stepper::<L>::new(&self.stepping, self.settings.epsilon);
        let mut g = Vec3::<L>::zero();
        // Each distinct object among the lanes is evaluated once for all of
        // them; lanes keep the gradient of their own object.
        let mut todo = hit;
        while todo.any() {
            let lane = (0..L::LANES).find(|&i| L::mask_lane(todo, i)).expect("a lane is set");
            let obj = id.lane(lane);
            let mine = todo & id.ge(L::of(obj)) & id.le(L::of(obj));
            let o = &self.objects[obj as usize];
            let grad = match self.gradients[obj as usize] {
                Some(n) => Vec3::of(n),
                None => stepper.gradient(
                    p,
                    #[inline(always)]
                    |q| o.distance(q),
                ),
            };
            g = Vec3::select(mine, grad, g);
            todo = todo & !mine;
        }
        let len = g.length();
        let ok = hit & len.gt(zero) & len.lt(L::of(f64::INFINITY));
        let n = Vec3::select(ok, g * (L::of(1.0) / L::select(ok, len, L::of(1.0))), Vec3::zero());
        Vec3::select(n.dot(d).gt(zero), -n, n)
    }

    /// Light arriving along `l` over `dist` from `q`, per lane (1 = all).
    #[inline(never)]
    fn visibility<L: Packet>(
        &self,
        q: Vec3<L>,
        l: Vec3<L>,
        dist: L,
        active: L::Mask,
        leaving: L,
        px: &mut PacketCounts<L>,
    ) -> L {
        isa::vectorized::<L, _>(
            #[inline(always)]
            || self.visibility_in(q, l, dist, active, leaving, px),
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
        px: &mut PacketCounts<L>,
    ) -> L {
        let (zero, one) = (L::of(0.0), L::of(1.0));
        let k = match self.settings.shadows {
            Shadows::None => return one,
            Shadows::Hard => None,
            Shadows::Soft { k } => Some(L::of(k)),
        };
        px.counters.shadow_rays += count::<L>(active);
        let st = Stepper::<L>::new(&self.shadow_stepping, self.settings.epsilon);
        // A soft shadow darkens by k·d/t wherever an object passes within
        // d < t/k of the ray, hit or not: with soft shadows every object
        // within dist/k of the segment counts.
        let reach = match self.settings.shadows {
            Shadows::Soft { k } => {
                (0..L::LANES).filter(|&i| L::mask_lane(active, i)).map(|i| dist.lane(i)).fold(0.0, f64::max) / k
            }
            _ => 0.0,
        };
        let c = &mut *px.candidates;
        self.select(&Rays { o: q, d: l, t_max: dist, active }, reach, c);
        let mut evals = zero;
        let mut walk = st.start(q);
        let mut t = zero;
        let mut vis = one;
        for _ in 0..self.settings.max_steps {
            active = active & t.lt(dist);
            if !active.any() {
                break;
            }
            let (d, _, n) = self.nearest(walk.point(&st, q, l), l, t, active, leaving, c);
            px.steps += L::select(active, one, zero);
            px.counters.lane_slots += L::LANES as u64;
            evals += L::select(active, L::of(n as f64), zero);
            let step = walk.advance(&st, l, d, dist, active);
            vis = L::select(step.hit, zero, vis);
            active = active & !step.hit;
            if let Some(k) = k {
                let penumbra = active & !step.back & t.gt(zero);
                vis = L::select(penumbra, vis.min(k * d / L::select(penumbra, t, one)), vis);
            }
            px.stalls += L::select(step.stalled, one, zero);
            if step.back.any() {
                c.rewind();
            }
            t = walk.t;
        }
        px.counters.sdf_evals += evals.sum() as u64;
        px.counters.rays_at_step_limit += count::<L>(active);
        vis
    }

    /// Per lane, the object a shadow or reflection ray from a hit leaves, if
    /// bounded steps may leave it out ([`PacketTracer::nearest`]); −1 for
    /// none.
    ///
    /// A convex object lies on one side of the plane tangent to it at the
    /// hit, and these rays start off the surface and move away from that
    /// plane (a reflection has r·n = −d·n > 0; shadow rays go only to lights
    /// with n·l > 0, specialized, and a light behind the surface adds
    /// nothing anyway): they cannot meet it again. Only with bounded steps,
    /// whose steps already differ from the unculled march's; the estimated
    /// normal at an edge of a box is a blend of the faces' normals, still
    /// a normal of a plane the box lies behind.
    #[inline(always)]
    fn leaving<L: Packet>(&self, id: L, hit: L::Mask) -> L {
        if !self.bounded {
            return L::of(-1.0);
        }
        L::from_fn(|i| {
            let object = id.lane(i);
            if L::mask_lane(hit, i) && self.convex[object as usize] { object } else { -1.0 }
        })
    }

    /// Material values of each hit lane (zero elsewhere).
    #[inline(always)]
    fn gather<L: Packet>(&self, id: L, hit: L::Mask, f: impl Fn(&Material) -> f64) -> L {
        L::from_fn(|i| if L::mask_lane(hit, i) { f(&self.materials[id.lane(i) as usize]) } else { 0.0 })
    }

    /// Direct light at the hit lanes: ambient plus Phong for every light.
    #[inline(always)]
    fn local<L: Packet>(&self, surface: &Surface<L>, px: &mut PacketCounts<L>) -> Vec3<L> {
        let Surface { p, n, d, id, hit } = *surface;
        let s = self.settings;
        let zero = L::of(0.0);
        let albedo = Vec3::new(
            self.gather(id, hit, |m| m.color.x),
            self.gather(id, hit, |m| m.color.y),
            self.gather(id, hit, |m| m.color.z),
        );
        let shininess = self.gather(id, hit, |m| m.shininess);
        let v = -d;
        let q = p + n * Stepper::<L>::new(&self.stepping, s.epsilon).offset(p);
        let mut color = albedo * L::of(s.ambient);
        // Specialized, a zero specular term (and its power) is left out.
        let specular = (s.specular != 0.0 || !self.specialize).then(|| L::of(s.specular));
        // The same object for every light's shadow ray.
        let leaving = self.leaving(id, hit);
        for &(light_pos, emission) in &self.lights {
            let to_light = Vec3::of(light_pos) - p;
            let r = to_light.length();
            let l = to_light * (L::of(1.0) / r);
            // Specialized, no shadow ray goes to a light behind the surface
            // (its response is zero).
            let lit = if self.specialize { hit & n.dot(l).gt(zero) } else { hit };
            if !lit.any() {
                continue;
            }
            let to_light_q = Vec3::of(light_pos) - q;
            let dist_q = to_light_q.length();
            let vis = self.visibility(q, to_light_q * (L::of(1.0) / dist_q), dist_q, lit, leaving, px);
            let lit = lit & vis.gt(zero);
            let response = shading::phong(n, l, v, albedo, specular, shininess);
            let add = Vec3::of(emission).mul_elem(response) * (shading::falloff(s.falloff, r) * vis);
            color = Vec3::select(lit, color + add, color);
        }
        color
    }

    /// One packet of camera rays: radiance, and the march of the first
    /// segment (for the AOVs).
    #[inline(always)]
    fn radiance<L: Packet>(
        &self,
        d: Vec3<L>,
        active: L::Mask,
        px: &mut PacketCounts<L>,
    ) -> (Vec3<L>, March<L>, Vec3<L>) {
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
            let m = self.march(o, d, active, leaving, px);
            px.counters.rays_at_step_limit += count::<L>(m.at_limit);
            let missed = active & !m.hit;
            total = Vec3::select(missed, total + background * throughput, total);
            let hit = m.hit;
            let p = o + d * m.t;
            let n = if hit.any() { self.normals(p, d, m.id, hit) } else { Vec3::zero() };
            let keep = first.is_none();
            px.counters.sdf_evals += 6 * count::<L>(hit);
            if hit.any() {
                let local = self.local(&Surface { p, n, d, id: m.id, hit }, px);
                let reflection = self.gather(m.id, hit, |mat| mat.reflection);
                total = Vec3::select(hit, total + local * (throughput * (L::of(1.0) - reflection)), total);
                throughput *= reflection;
                // Specialized, only reflective surfaces spawn reflection rays
                // (the others' would be weighted by zero).
                let reflects = if self.specialize { hit & reflection.gt(zero) } else { hit };
                active = if depth < s.max_depth { reflects } else { L::mask_from_fn(|_| false) };
                px.counters.reflection_rays += count::<L>(active);
                o = p + n * Stepper::<L>::new(&self.stepping, s.epsilon).offset(p);
                d = d.reflect(n);
                leaving = self.leaving(m.id, hit);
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

/// The culling margin of exact culling beyond the slack: objects that no
/// ray of a packet passes within this of are not its candidates, and
/// lanes farther than this from everything go to the hierarchy. Twice the
/// mean bounding radius: on bench96 (1000x500, f32) a margin of 0.5 took
/// 0.92 s, 2 and 5 took 0.77–0.82 s (mean radius there: about 1.6).
fn exact_reach(scene: &Scene) -> f64 {
    let radii: Vec<f64> = scene.objects.iter().filter_map(|o| o.shape.bounding_radius()).collect();
    if radii.is_empty() { 1.0 } else { 2.0 * radii.iter().sum::<f64>() / radii.len() as f64 }
}

/// Slack added to every bound so that rounding in the bound test (in the
/// packet's precision) never culls an object a ray reaches: a few hit
/// epsilons (rays start 10 of them off a surface) plus 1e-4 of the scene's
/// extent, far above f32 rounding of coordinates that large.
fn cull_margin(scene: &Scene, settings: &Settings, camera: DVec3) -> f64 {
    let mut extent = camera.length() + settings.max_distance;
    for o in &scene.objects {
        if let Some(r) = o.shape.bounding_radius() {
            extent = extent.max(o.position.length() + r);
        }
    }
    for l in &scene.lights {
        extent = extent.max(l.position.length());
    }
    (OFFSET_EPSILONS + 4.0) * settings.epsilon + 1e-4 * extent
}

/// The hit points of a packet: position, facing normal, incoming direction,
/// object id, and which lanes hit.
#[derive(Clone, Copy)]
struct Surface<L: Packet> {
    p: Vec3<L>,
    n: Vec3<L>,
    d: Vec3<L>,
    id: L,
    hit: L::Mask,
}

/// Work counted per lane during one packet (steps) and per packet (the
/// rest), and the scratch list of objects the current march evaluates.
struct PacketCounts<'c, L> {
    steps: L,
    /// Per lane, the steps of `steps` that did not move their ray.
    stalls: L,
    counters: Counters,
    candidates: &'c mut Candidates,
}

/// Number of set lanes.
#[inline(always)]
fn count<L: Packet>(m: L::Mask) -> u64 {
    (0..L::LANES).filter(|&i| L::mask_lane(m, i)).count() as u64
}

impl isa::BandKernel for PacketTracer<'_> {
    #[inline(always)]
    fn band<L: Packet>(&self, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
        let s = self.settings;
        let n = s.spp;
        let rows = out.len() / width;
        let (tile_w, _) = isa::tile_shape(L::LANES);
        // Lane i of a packet is the pixel (x0 + dx(i), y0 + dy(i)).
        let dx = |i: usize| i % tile_w;
        let dy = |i: usize| i / tile_w;
        let ys = L::from_fn(|i| (y0 as usize + dy(i)) as f64);
        let mut counters = Counters::default();
        // Taken out of the thread-local rather than used inside `with`: a
        // closure there would be compiled without this kernel's target
        // features.
        let mut candidates = CANDIDATES.take();
        for x0 in (0..width).step_by(tile_w) {
            let live = L::mask_from_fn(|i| x0 + dx(i) < width && dy(i) < rows);
            let xs = L::from_fn(|i| (x0 + dx(i)) as f64);
            let mut px = PacketCounts {
                steps: L::of(0.0),
                stalls: L::of(0.0),
                counters: Counters::default(),
                candidates: &mut candidates,
            };
            let mut sum = Vec3::<L>::zero();
            let mut at_limit = L::mask_from_fn(|_| false);
            let mut aov: Option<(March<L>, Vec3<L>)> = None;
            for b in 0..n {
                for a in 0..n {
                    // The film position in f64, rounded once, as the scalar
                    // engines compute it.
                    let u = L::from_fn(|i| (x0 + dx(i)) as f64 + (a as f64 + 0.5) / n as f64);
                    let v = L::from_fn(|i| (y0 as usize + dy(i)) as f64 + (b as f64 + 0.5) / n as f64);
                    let d = self.camera.direction(u, v);
                    px.counters.primary_rays += count::<L>(live);
                    let (radiance, m, normal) = self.radiance(d, live, &mut px);
                    at_limit = at_limit | m.at_limit;
                    sum = sum + radiance;
                    if n % 2 == 1 && a == n / 2 && b == n / 2 {
                        aov = Some((m, normal));
                    }
                }
            }
            if aov.is_none() {
                // Even spp: one more ray through the pixel centres, unshaded.
                let d = self.camera.direction(xs + L::of(0.5), ys + L::of(0.5));
                px.counters.primary_rays += count::<L>(live);
                let m = self.march(Vec3::of(self.camera.origin), d, live, L::of(-1.0), &mut px);
                px.counters.rays_at_step_limit += count::<L>(m.at_limit);
                at_limit = at_limit | m.at_limit;
                let p = Vec3::of(self.camera.origin) + d * m.t;
                let normal = if m.hit.any() { self.normals(p, d, m.id, m.hit) } else { Vec3::zero() };
                px.counters.sdf_evals += 6 * count::<L>(m.hit);
                aov = Some((m, normal));
            }
            let (m, normal) = aov.expect("set above");
            let mean = sum * L::of(1.0 / (n * n) as f64);
            for i in (0..L::LANES).filter(|&i| L::mask_lane(live, i)) {
                let hit = L::mask_lane(m.hit, i);
                out[dy(i) * width + x0 + dx(i)] = Pixel {
                    rgb: [mean.x.lane(i) as f32, mean.y.lane(i) as f32, mean.z.lane(i) as f32],
                    depth: if hit { m.t.lane(i) as f32 } else { f32::INFINITY },
                    normal: if hit {
                        [normal.x.lane(i) as f32, normal.y.lane(i) as f32, normal.z.lane(i) as f32]
                    } else {
                        [0.0; 3]
                    },
                    object_id: if hit { m.id.lane(i) as f32 } else { Pixel::MISS_ID },
                    steps: px.steps.lane(i) as f32,
                    stalls: px.stalls.lane(i) as f32,
                };
            }
            px.counters.steps += px.steps.sum() as u64;
            px.counters.stalls += px.stalls.sum() as u64;
            px.counters.pixels_at_step_limit += count::<L>(at_limit & live);
            counters += px.counters;
        }
        CANDIDATES.set(candidates);
        counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{Baseline, Engine};

    /// Same hits, depths, normals, ids and step counts; radiance equal up to
    /// `rel` (reflections are summed iteratively here and recursively in the
    /// scalar integrator, which can round the last bit differently).
    fn assert_same(a: &Image, b: &Image, rel: f32, what: &str) {
        let close = |p: &Pixel, q: &Pixel| {
            let rgb = p.rgb.iter().zip(&q.rgb).all(|(x, y)| (x - y).abs() <= rel * x.abs().max(y.abs()));
            rgb && p.depth == q.depth && p.normal == q.normal && p.object_id == q.object_id && p.steps == q.steps
        };
        let differ = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| !close(p, q)).count();
        if let Some((p, q)) = a.pixels.iter().zip(&b.pixels).find(|(p, q)| !close(p, q)) {
            eprintln!("{what}: first difference {p:?} vs {q:?}");
        }
        assert_eq!(differ, 0, "{what}: {differ} of {} pixels differ", a.pixels.len());
    }

    /// Every instruction set this CPU has renders the baseline's image, in
    /// f64 and in f32, to the last bit but for the order of one sum: lane
    /// arithmetic is the scalar arithmetic.
    #[test]
    fn every_isa_matches_the_scalar_engines() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.json");
        let scene = Scene::load(&path).unwrap();
        // 37 columns: packets of every width end in a partial packet.
        let settings = Settings { width: 37, height: 21, spp: 3, ..scene.settings.clone() };
        let job = |precision| Job {
            scene: &scene,
            settings: &settings,
            precision,
            culling: Culling::Off,
            specialize: true,
            progress: &|_| {},
        };
        let (base64, base_counts) = Baseline.render(&job(Precision::F64));
        let mut f32_images = Vec::new();
        for name in ["portable", "avx2", "avx512"] {
            let Some(isa) = Isa::by_name(name) else { continue };
            let (img, counts) = render_with(&job(Precision::F64), isa);
            assert_same(&img, &base64, 1e-12, &format!("{name} f64 vs baseline f64"));
            assert_eq!(counts.steps, base_counts.steps, "{name}: march steps differ");
            assert_eq!(counts.rays(), base_counts.rays(), "{name}: ray counts differ");
            f32_images.push((name, render_with(&job(Precision::F32), isa).0));
        }
        let (base_f32, _) = Baseline.render(&job(Precision::F32));
        for (name, img) in &f32_images {
            assert_same(img, &base_f32, 1e-6, &format!("{name} f32 vs baseline f32"));
        }
    }
}
