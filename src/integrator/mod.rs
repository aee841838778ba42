//! The one integrator: sphere tracing, shadows, normals, direct light,
//! reflections and the sample and AOV rules of a pixel, written once for
//! every engine and every number type.
//!
//! Everything here is generic over a [`Packet`]: a bundle of rays side by
//! side, each lane one ray, with masks for the lanes still going. A SIMD
//! engine runs it on packets of 4 to 16 rays; the scalar engines run the
//! same code on packets of one (`f64`, `f32` or the flop counter), where a
//! mask is a `bool` and every select a branch. So there is one march, one
//! shadow loop, one reflection rule: engines cannot drift apart, and a
//! change to the shading is made once.
//!
//! What an engine decides is how to answer "how far is the scene from these
//! rays' points, and which object is nearest?": that is [`SceneDistance`],
//! which the baseline's object list, the algorithmic engine's
//! closest-object cache and the `simd` engine's culling strategies
//! implement. Besides that, engines differ in layout (their packet type)
//! and threading ([`crate::engine`]).
//!
//! The pieces, one concept per file:
//! - [`march`](march): the camera/reflection march and the shadow march;
//! - [`shade`](shade): normals, direct light and reflections of a packet;
//! - [`band`](band): the tiles of a band of rows, their samples and AOVs.
//!
//! The formulas themselves are elsewhere: the SDFs in `sdf/`, the step rule
//! in `stepping.rs`, Phong and the falloff in `shading.rs`, the camera in
//! `camera.rs`, each stated in `docs/shading.md`.

mod band;
mod march;
mod shade;

use crate::camera::Camera;
use crate::instance::Instance;
use crate::real::Packet;
use crate::scene::{Material, Scene};
use crate::settings::Settings;
use crate::stats::Counters;
use crate::stepping::Stepping;
use crate::vector::Vec3;
use glam::DVec3;

pub use crate::stepping::OFFSET_EPSILONS;

/// The distance to a whole scene, as an engine chooses to compute it, for
/// packets of type `L`.
///
/// A march calls [`begin`](Self::begin) once, then
/// [`nearest`](Self::nearest) at every step; marches follow each other (a
/// camera march, then its shadow rays, then its reflection), never nest, so
/// one scratch space serves them all.
pub trait SceneDistance<L: Packet>: Sync {
    /// What the engine keeps during a march (the cache of the closest
    /// object, the candidate objects of a packet). One per band of rows.
    type Scratch;

    /// Scratch space for a band (taken, for example, from a thread-local
    /// so that the render loop does not allocate).
    fn scratch(&self) -> Self::Scratch;

    /// Gives the band's scratch space back.
    fn give_back(&self, _scratch: Self::Scratch) {}

    /// Prepares the march of `rays`. `from_camera`: they start at the
    /// camera origin. `reach`: besides what the rays hit, they need the
    /// distance of every object within `reach` of their segments (soft
    /// shadows darken near misses; 0 otherwise).
    fn begin(&self, rays: &Rays<L>, from_camera: bool, reach: f64, scratch: &mut Self::Scratch);

    /// Per lane, the distance to the scene at the probe's points and the
    /// nearest object's index (−1 for none), and how many objects' SDFs
    /// that took for each active lane.
    fn nearest(&self, at: &Probe<L>, scratch: &mut Self::Scratch) -> (L, L, u32);

    /// A relaxed step overshot and some lane went back to an earlier t:
    /// whatever the scratch knows that holds only from the last t on must
    /// be forgotten.
    fn rewind(&self, _scratch: &mut Self::Scratch) {}

    /// The distance to object `id` alone, on every lane.
    fn object(&self, id: usize, p: Vec3<L>) -> L;

    /// The scene distance soft shadow rays march with, where it is another
    /// one ([`begin_penumbra`](Self::begin_penumbra)).
    type Penumbra: SceneDistance<L, Scratch = Self::Scratch>;

    /// Begins the march of the soft shadow rays `rays` (which need the
    /// distance of everything within `reach` of their segments) on
    /// `scratch`, and returns the scene distance they march with instead of
    /// this one, if any, begun in its place: a penumbra samples the distance
    /// at every step, so an engine may march them with other distances than
    /// camera rays, and may choose by what its own beginning found. The
    /// default: this one, begun as any march.
    #[inline(always)]
    fn begin_penumbra(&self, rays: &Rays<L>, reach: f64, scratch: &mut Self::Scratch) -> Option<Self::Penumbra> {
        self.begin(rays, false, reach, scratch);
        None
    }

    /// Per lane, the object that shadow and reflection rays from a hit on
    /// `id` at `p` may leave out of their distances, or −1: an engine whose
    /// steps skip what they cannot reach may leave out the object a ray
    /// leaves where it lies behind its tangent plane
    /// ([`Shape::lies_behind_tangent_plane`](crate::sdf::Shape::lies_behind_tangent_plane)).
    /// The default leaves out nothing.
    #[inline(always)]
    fn leaving(&self, _id: L, _hit: L::Mask, _p: Vec3<L>) -> L {
        L::of(-1.0)
    }
}

/// A packet of rays: origins, unit directions, how far each may go, and
/// which lanes are live.
#[derive(Clone, Copy)]
pub struct Rays<L: Packet> {
    pub o: Vec3<L>,
    pub d: Vec3<L>,
    pub t_max: L,
    pub active: L::Mask,
}

/// Where a packet's rays are at one step of a march: what
/// [`SceneDistance::nearest`] is asked about.
#[derive(Clone, Copy)]
pub struct Probe<L: Packet> {
    /// The points, at `t` along the unit directions `dir`.
    pub p: Vec3<L>,
    pub dir: Vec3<L>,
    pub t: L,
    /// The lanes still marching.
    pub active: L::Mask,
    /// Per lane, the object a secondary ray starts on and may leave out
    /// (see [`SceneDistance::leaving`]), −1 for none.
    pub leaving: L,
}

/// How a packet march ended, per lane.
#[derive(Clone, Copy)]
pub struct March<L: Packet> {
    /// Distance along the ray where it stopped.
    pub t: L,
    /// The object hit (−1 where none was).
    pub id: L,
    pub hit: L::Mask,
    /// Lanes that ran out of steps.
    pub at_limit: L::Mask,
}

/// The work of one packet: steps per lane (the AOVs), the rest summed.
struct Tally<'s, L, X> {
    steps: L,
    /// Per lane, the steps of `steps` that did not move their ray.
    stalls: L,
    counters: Counters,
    scratch: &'s mut X,
}

/// The integrator of one render: the scene's shading data in the form the
/// marches read, and the engine's [`SceneDistance`].
pub struct Integrator<'a, S> {
    distance: S,
    settings: &'a Settings,
    materials: Vec<Material>,
    lights: Vec<(DVec3, DVec3)>,
    camera: Camera,
    /// The step rule of camera and reflection rays, and of shadow rays (see
    /// [`Stepping::for_shapes`] and [`Stepping::for_shadows`]).
    stepping: Stepping,
    shadow_stepping: Stepping,
    /// Per object, its world-frame gradient where that is constant (planes:
    /// [`Instance::constant_gradient`]), found once per render.
    gradients: Vec<Option<DVec3>>,
    /// Whether to leave out what contributes nothing (see
    /// [`RenderOptions::specialize`](crate::engine::RenderOptions::specialize)).
    specialize: bool,
}

impl<'a, S> Integrator<'a, S> {
    pub fn new(scene: &Scene, settings: &'a Settings, specialize: bool, distance: S) -> Self {
        let conv = settings.rotation_convention;
        let stepping = settings.stepping.for_shapes(scene.objects.iter().map(|o| &o.shape));
        let instance = if specialize { Instance::skipping_identity } else { Instance::new };
        Integrator {
            distance,
            settings,
            materials: scene.objects.iter().map(|o| o.material.clone()).collect(),
            lights: scene.lights.iter().map(|l| (l.position, l.emission)).collect(),
            camera: Camera::new(&scene.camera, conv, settings.width, settings.height),
            stepping,
            shadow_stepping: stepping.for_shadows(settings.shadows),
            gradients: scene.objects.iter().map(|o| instance(o.shape.clone(), o, conv).constant_gradient()).collect(),
            specialize,
        }
    }

    /// The engine's scene distance.
    pub fn distance(&self) -> &S {
        &self.distance
    }
}

impl<L: Packet, S: SceneDistance<L>> crate::simd::isa::BandKernel<L> for Integrator<'_, S> {
    #[inline(always)]
    fn band(&self, y0: u32, width: usize, out: &mut [crate::film::Pixel]) -> Counters {
        self.band::<L>(y0, width, out)
    }
}
