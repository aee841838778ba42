//! The `simd` engine: SIMD across rays.
//!
//! Rays travel in packets of `L::LANES` pixels, a tile as square as the lane
//! count allows (see [`isa::tile_shape`]), through the one integrator of
//! [`crate::integrator`]; a step evaluates each candidate object's SDF once
//! for all lanes (the generic SDF code, instantiated for
//! [`Lanes`](crate::simd::Lanes)). Lanes that are done (hit, missed, or
//! padding past the image edge) are masked off; a packet steps while any
//! lane is active. Per lane the arithmetic is that of the scalar engines,
//! so with culling off or exact its images are theirs to the bit.
//!
//! What this engine adds is how it answers the integrator's question, the
//! distance to the scene for a packet's points: a culling strategy, each a
//! [`Culler`] over the same [`Prepared`] scene, which [`Culled`] makes the
//! integrator's [`SceneDistance`].
//! - [`Unculled`] (`--culling off`): every object at every step.
//! - [`Exact`](exact::Exact) (`exact`): skips an object only where a bound
//!   proves it farther than the nearest; the distance is the full scene's.
//! - [`Bounded`](bounded::Bounded) (`bounded`, the default): also skips the
//!   objects a step cannot reach, so steps are longer (never into an
//!   object) and marches shorter.
//!
//! The files, bottom-up:
//! - `bounds.rs`: each object's bound (a ball or a half-space), the stretch
//!   of t where a packet's rays are near one, box tests for the hierarchy;
//! - `candidates.rs`: the objects a packet's march may need, chosen once
//!   per march through the ball hierarchy and the plane tree;
//! - `bounded.rs` and `exact.rs`: the two culled nearest-distance queries;
//! - this file: the prepared scene, the unculled query, and the engine
//!   that picks a strategy and runs the integrator's bands on the lanes of
//!   the instruction set chosen at run time.

mod bounded;
mod bounds;
mod candidates;
mod exact;

use super::{Culling, Engine, Job, Precision, render_by_bands};
use crate::bvh::Bvh;
use crate::error::Result;
use crate::film::Film;
use crate::instance::Instance;
use crate::integrator::{Integrator, OFFSET_EPSILONS, Probe, Rays, SceneDistance};
use crate::planes::{HalfSpace, PlaneTree};
use crate::real::{Constant, MAX_LANES, Packet};
use crate::scene::Scene;
use crate::sdf::Shape;
use crate::settings::Settings;
use crate::simd::{Isa, isa};
use crate::stats::Counters;
use crate::vector::Vec3;
use bounded::Bounded;
use bounds::Bound;
use candidates::{CANDIDATES, Candidates};
use exact::Exact;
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

    fn render(&self, job: &Job, film: &mut Film) -> Result<Counters> {
        render_with(job, film, Isa::choose())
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

/// What [`PlaneCulling`] the renderer would use for `scene`: read from the
/// scene prepared as a render prepares it.
pub fn plane_culling(scene: &Scene) -> PlaneCulling {
    let prepared = Prepared::new(scene, &scene.settings, Culling::DEFAULT, true);
    PlaneCulling { planes: prepared.unbounded.len(), tree: prepared.planes.is_some(), walls: prepared.walls.len() }
}

/// Renders with the lanes of `isa`, one band of packet tiles per task, with
/// the culling strategy `job.culling` names.
pub(crate) fn render_with(job: &Job, film: &mut Film, isa: Isa) -> Result<Counters> {
    let prepared = Prepared::new(job.scene, job.settings, job.culling, job.specialize);
    match job.culling {
        Culling::Off => run(job, film, isa, Culled(Unculled { scene: &prepared })),
        Culling::Exact => run(job, film, isa, Culled(Exact { scene: &prepared })),
        Culling::Bounded => run(job, film, isa, Culled(Bounded::new(&prepared, job.settings))),
    }
}

/// Runs the integrator with the scene distance `distance` on every band.
fn run<'j, C>(job: &Job<'j>, film: &mut Film, isa: Isa, distance: C) -> Result<Counters>
where
    Integrator<'j, C>: isa::KernelsF32 + isa::KernelsF64,
{
    let integrator = Integrator::new(job.scene, job.settings, job.specialize, distance);
    let (f32s, f64s) = isa.lanes();
    let lanes = if job.precision == Precision::F32 { f32s } else { f64s };
    let (_, band) = isa::tile_shape(lanes);
    let width = job.settings.width as usize;
    render_by_bands(job, film, band as u32, |y0, out| match job.precision {
        Precision::F32 => isa::band_f32(isa, &integrator, y0, width, out),
        Precision::F64 => isa::band_f64(isa, &integrator, y0, width, out),
    })
}

/// Most planes that packets test one by one for candidates; more go into
/// a [`PlaneTree`].
const PLANE_TREE_MIN: usize = 32;

/// Most planes a packet clips its segments by ([`Bounded::walled`]).
const WALLS: usize = 32;

/// The scene as the culling strategies read it: the objects, their bounds
/// and properties, and the structures that find a packet's candidates.
pub(crate) struct Prepared {
    /// All objects by index (specialized: with the rotation skipped where it
    /// is the identity), and their bounds.
    objects: Vec<Instance<Shape>>,
    bounds: Vec<Bound>,
    /// Per object, whether its SDF is 1-Lipschitz (see
    /// [`Candidate`](candidates::Candidate)).
    lipschitz: Vec<bool>,
    /// Per object, a plane's unit normal in the world frame (the gradient of
    /// its distance), `None` for the other shapes: bounded steps take a
    /// plane's distance along each ray (see [`Bounded`]).
    plane_normals: Vec<Option<[Constant; 3]>>,
    /// Per object, its SDF at its position (+∞ where that bounds nothing:
    /// the Mandelbulb, planes): see [`Exact::upper_distance`].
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
    /// where each ray first meets one of them ([`Bounded::walled`]).
    walls: Vec<[Constant; 4]>,
    /// How far from a bound a ray must pass for exact culling to leave the
    /// object out of the packet's candidates: the slack and [`exact_reach`]
    /// (bounded culling's candidates are those within the slack).
    exact_margin: f64,
    /// The slack added to bounds so that rounding never culls an object a
    /// ray reaches (see [`cull_margin`]).
    slack: f64,
    /// The largest over-relaxation of any march (1: none): a step can be
    /// that many times the distance.
    relaxation: f64,
}

impl Prepared {
    pub(crate) fn new(scene: &Scene, settings: &Settings, culling: Culling, specialize: bool) -> Self {
        let conv = settings.rotation_convention;
        let camera = crate::camera::Camera::new(&scene.camera, conv, settings.width, settings.height);
        let instance = if specialize { Instance::skipping_identity } else { Instance::new };
        let objects: Vec<_> = scene.objects.iter().map(|o| instance(o.shape.clone(), o, conv)).collect();
        let bounds: Vec<Bound> = objects.iter().map(Bound::of).collect();
        let mut balls = Vec::new();
        let mut unbounded = Vec::new();
        for (i, b) in bounds.iter().enumerate() {
            match *b {
                Bound::Ball { center, radius } => balls.push((i as u32, center, radius)),
                Bound::HalfSpace(_) => unbounded.push(i as u32),
            }
        }
        let slack = cull_margin(scene, settings, camera.origin);
        let half_spaces: Vec<HalfSpace> = unbounded
            .iter()
            .map(|&item| match bounds[item as usize] {
                Bound::HalfSpace(h) => HalfSpace { item, normal: h.normal, offset: h.offset },
                Bound::Ball { .. } => unreachable!("only planes are unbounded"),
            })
            .collect();
        let planes = (culling != Culling::Off && unbounded.len() > PLANE_TREE_MIN)
            .then(|| PlaneTree::build(&half_spaces, camera.origin, 0.25 * settings.max_distance));
        // Only bounded culling ends segments at walls: exact culling chooses
        // its candidates on its own path, and without culling there are
        // none to choose.
        let walls = if culling == Culling::Bounded {
            crate::planes::walls(&half_spaces, camera.origin, WALLS)
                .iter()
                .map(|h| [h.normal.x, h.normal.y, h.normal.z, h.offset].map(Constant::new))
                .collect()
        } else {
            Vec::new()
        };
        let stepping = settings.stepping.for_shapes(scene.objects.iter().map(|o| &o.shape));
        Prepared {
            exact_margin: slack + exact_reach(scene),
            slack,
            relaxation: stepping.relaxation.max(stepping.for_shadows(settings.shadows).relaxation),
            bounds,
            lipschitz: objects.iter().map(|o| o.shape.is_lipschitz()).collect(),
            plane_normals: objects
                .iter()
                .map(|o| o.constant_gradient().map(|g| g.to_array().map(Constant::new)))
                .collect(),
            // The SDF at the centre bounds the distance from above only for
            // a true distance with a centre.
            centre_distance: objects
                .iter()
                .map(|o| match (o.shape.is_lipschitz(), o.shape.bounding_radius()) {
                    (true, Some(_)) => o.distance(Vec3::<f64>::of(o.position)),
                    _ => f64::INFINITY,
                })
                .collect(),
            bvh: Bvh::build(&balls),
            planes,
            walls,
            unbounded,
            objects,
        }
    }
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

/// A culling strategy: how a packet's march chooses the objects it may
/// need ([`begin`](Self::begin)) and finds the distance among them at each
/// step ([`nearest`](Self::nearest)), over the prepared scene. [`Culled`]
/// makes one the integrator's [`SceneDistance`].
pub(crate) trait Culler: Sync {
    /// The strategy of soft shadow rays (see [`SceneDistance::begin_penumbra`]).
    type Penumbra: Culler;

    fn scene(&self) -> &Prepared;

    /// Chooses the candidates of the march of `rays`, which need every
    /// object within `reach` of their segments too (soft shadows).
    fn begin<L: Packet>(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates);

    /// As [`SceneDistance::nearest`], from the candidates `c`.
    fn nearest<L: Packet>(&self, at: &Probe<L>, c: &mut Candidates) -> (L, L, u32);

    /// As [`SceneDistance::leaving`].
    #[inline(always)]
    fn leaving<L: Packet>(&self, _id: L, _hit: L::Mask, _p: Vec3<L>) -> L {
        L::of(-1.0)
    }

    /// As [`SceneDistance::begin_penumbra`].
    #[inline(always)]
    fn begin_penumbra<L: Packet>(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates) -> Option<Self::Penumbra> {
        self.begin(rays, reach, c);
        None
    }
}

/// A [`Culler`] as the integrator's scene distance, with the candidate
/// lists of a thread as its scratch space.
pub(crate) struct Culled<C>(C);

impl<L: Packet, C: Culler> SceneDistance<L> for Culled<C> {
    type Scratch = Candidates;
    type Penumbra = Culled<C::Penumbra>;

    #[inline(always)]
    fn begin_penumbra(&self, rays: &Rays<L>, reach: f64, c: &mut Candidates) -> Option<Self::Penumbra> {
        self.0.begin_penumbra(rays, reach, c).map(Culled)
    }

    fn scratch(&self) -> Candidates {
        // Taken out of the thread-local rather than used inside `with`: a
        // closure there would be compiled without the kernel's target
        // features.
        CANDIDATES.take()
    }

    fn give_back(&self, scratch: Candidates) {
        CANDIDATES.set(scratch);
    }

    #[inline(always)]
    fn begin(&self, rays: &Rays<L>, _from_camera: bool, reach: f64, c: &mut Candidates) {
        self.0.begin(rays, reach, c);
    }

    #[inline(always)]
    fn nearest(&self, at: &Probe<L>, c: &mut Candidates) -> (L, L, u32) {
        self.0.nearest(at, c)
    }

    /// Forgets every lower bound in t (see [`Candidates::rewind`]).
    #[inline(always)]
    fn rewind(&self, c: &mut Candidates) {
        c.rewind();
    }

    #[inline(always)]
    fn object(&self, id: usize, p: Vec3<L>) -> L {
        self.0.scene().objects[id].distance(p)
    }

    #[inline(always)]
    fn leaving(&self, id: L, hit: L::Mask, p: Vec3<L>) -> L {
        self.0.leaving(id, hit, p)
    }
}

/// `--culling off`: every object's distance at every step, in scene order.
pub(crate) struct Unculled<'p> {
    scene: &'p Prepared,
}

impl Culler for Unculled<'_> {
    type Penumbra = Self;

    fn scene(&self) -> &Prepared {
        self.scene
    }

    #[inline(always)]
    fn begin<L: Packet>(&self, _rays: &Rays<L>, _reach: f64, _c: &mut Candidates) {}

    #[inline(always)]
    fn nearest<L: Packet>(&self, at: &Probe<L>, _c: &mut Candidates) -> (L, L, u32) {
        let p = at.p;
        let mut near = Nearest::<L>::new();
        for (i, o) in self.scene.objects.iter().enumerate() {
            near.offer(i as u32, i, o.distance(p));
        }
        (near.best, near.id, near.evaluated)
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
/// extent. The extent part covers f32's hit shell, whose epsilon floor
/// grows as 2u·t (1.2e-7 of the distance: a ray passing that close to an
/// object far away hits it) and the rounding of coordinates that large:
/// about 800 times the shell at the scene's extent. Without it bounded
/// culling misses what culling off hits (the stress scene
/// `ray_in_the_f32_hit_shell_of_a_sphere_at_1e5`, docs/mutants.md).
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

/// A scene of `objects` (their JSON, comma-separated) seen by one camera and
/// lit by one light: the scene of the strategies' unit tests.
#[cfg(test)]
fn test_scene(objects: &str) -> Scene {
    let json = format!(
        r#"{{"camera": {{"fov": 40, "position": [0, 0, -10], "rotation": [0, 0, 0]}},
        "pointlight": {{"position": [0, 5, -5], "emission": [1, 1, 1]}}, "objects": [{objects}]}}"#
    );
    Scene::from_json(&json, "test.json").unwrap()
}

/// `n` planes around the origin, their normals on a Fibonacci sphere, 3 to
/// 57 from it, as (normal, distance), and the scene of them.
#[cfg(test)]
fn planes_around(n: usize) -> (Vec<(glam::DVec3, f64)>, Scene) {
    let planes: Vec<(glam::DVec3, f64)> = (0..n)
        .map(|i| {
            let (a, z) = (i as f64 * 2.399963, 1.0 - 2.0 * (i as f64 + 0.5) / n as f64);
            let r = (1.0 - z * z).sqrt();
            (glam::DVec3::new(r * a.cos(), r * a.sin(), z), 3.0 + (i % 7) as f64 * 9.0)
        })
        .collect();
    let objects: Vec<String> = planes
        .iter()
        .map(|(n, far)| {
            let n = [n.x, n.y, n.z];
            format!(
                r#"{{"kind": "plane", "position": [0, 0, 0], "params": {{"normal": {n:?}, "displacement": {}}}}}"#,
                -far
            )
        })
        .collect();
    let scene = test_scene(&objects.join(","));
    (planes, scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{Baseline, Engine};
    use crate::film::{Image, Pixel};

    /// A render into a whole film.
    fn whole(render: impl FnOnce(&mut Film) -> Result<Counters>) -> (Image, Counters) {
        let mut film = Film::Whole(Image::new(0, 0));
        let counters = render(&mut film).unwrap();
        let Film::Whole(image) = film else { unreachable!() };
        (image, counters)
    }

    /// Bounded culling's steps differ from the unculled march's, so its
    /// image is held, as in tests/agreement.rs, to 99.9% of the 8-bit
    /// values within 1/255 of the baseline's; in both precisions and every
    /// instruction set, on the showcase (a torus, a box frame, planes,
    /// reflections) at [`Small`]'s size.
    #[test]
    fn bounded_culling_keeps_the_baselines_image_on_every_isa() {
        let small = Small::showcase();
        let job = |precision, culling| small.job(precision, culling);
        for precision in [Precision::F64, Precision::F32] {
            let (base, _) = whole(|film| Baseline.render(&job(precision, Culling::Off), film));
            let base = crate::output::srgb8(&base, 1.0);
            for isa in ["portable", "avx2", "avx512"].into_iter().filter_map(Isa::by_name) {
                let (img, _) = whole(|film| render_with(&job(precision, Culling::Bounded), film, isa));
                let img = crate::output::srgb8(&img, 1.0);
                let within = img.iter().zip(&base).filter(|(p, q)| p.abs_diff(**q) <= 1).count();
                let share = within as f64 / base.len() as f64;
                assert!(share >= 0.999, "{isa:?} {}: {share:.4} of values within 1/255", precision.name());
            }
        }
    }

    /// The showcase at 37x21 with spp 3 (37 columns: packets of every
    /// width end in a partial packet), and the jobs that render it.
    struct Small {
        scene: Scene,
        settings: Settings,
        never: std::sync::atomic::AtomicBool,
    }

    impl Small {
        fn showcase() -> Small {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.json");
            let scene = Scene::load(&path).unwrap();
            let settings = Settings { width: 37, height: 21, spp: 3, ..scene.settings.clone() };
            Small { scene, settings, never: std::sync::atomic::AtomicBool::new(false) }
        }

        fn job(&self, precision: Precision, culling: Culling) -> Job<'_> {
            Job {
                scene: &self.scene,
                settings: &self.settings,
                precision,
                culling,
                specialize: true,
                progress: &|_| {},
                cancel: &self.never,
                bands_started: std::sync::OnceLock::new(),
            }
        }
    }

    /// The number of pixels of `a` and `b` that differ in any bit of any
    /// layer, printing the first.
    fn differing(a: &Image, b: &Image, what: &str) -> usize {
        let same = |p: &Pixel, q: &Pixel| {
            let bits = |x: &Pixel| {
                let mut v: Vec<u32> = x.rgb.iter().chain(&x.normal).map(|c| c.to_bits()).collect();
                v.extend([x.depth, x.object_id, x.steps, x.stalls].map(f32::to_bits));
                v
            };
            bits(p) == bits(q)
        };
        let differ = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| !same(p, q)).count();
        if let Some((p, q)) = a.pixels.iter().zip(&b.pixels).find(|(p, q)| !same(p, q)) {
            eprintln!("{what}: first difference {p:?} vs {q:?}");
        }
        differ
    }

    /// Every instruction set this CPU has renders the baseline's image to
    /// the last bit, in f64 and in f32, with culling off and exact, and
    /// counts the same rays, steps and (culling off) SDF evaluations: one
    /// integrator, and lane arithmetic that is the scalar arithmetic.
    #[test]
    fn every_isa_renders_the_baselines_image_to_the_bit() {
        let small = Small::showcase();
        let job = |precision, culling| small.job(precision, culling);
        let mut skipped = Vec::new();
        for precision in [Precision::F64, Precision::F32] {
            let (base, base_counts) = whole(|film| Baseline.render(&job(precision, Culling::Off), film));
            for name in ["portable", "avx2", "avx512"] {
                let Some(isa) = Isa::by_name(name) else {
                    skipped.push(name);
                    continue;
                };
                for culling in [Culling::Off, Culling::Exact] {
                    let what = format!("{name} {} culling {}", precision.name(), culling.name());
                    let (img, counts) = whole(|film| render_with(&job(precision, culling), film, isa));
                    assert_eq!(differing(&img, &base, &what), 0, "{what}: pixels differ from the baseline's");
                    assert_eq!(counts.steps, base_counts.steps, "{what}: march steps differ");
                    assert_eq!(counts.rays(), base_counts.rays(), "{what}: ray counts differ");
                    if culling == Culling::Off {
                        assert_eq!(counts.sdf_evals, base_counts.sdf_evals, "{what}: SDF evaluations differ");
                    }
                }
            }
        }
        if !skipped.is_empty() {
            eprintln!("instruction sets this CPU lacks, not tested: {skipped:?}");
        }
    }
}
