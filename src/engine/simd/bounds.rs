//! Bounds of objects and what a packet's rays do near them: the ball or
//! half-space each object lies in ([`Bound`]), the stretch of t over which
//! some ray of a packet is near one ([`Span`]), and the box tests of the
//! ball hierarchy ([`Slabs`], [`box_may_be_nearer`]).

use crate::bvh::Aabb;
use crate::instance::Instance;
use crate::integrator::Rays;
use crate::real::{Constant, Mask, Packet};
use crate::sdf::{HalfSpace, Shape};
use crate::vector::Vec3;
use glam::DVec3;

/// A conservative bound of one object: no point where its SDF is below the
/// hit epsilon lies outside it.
#[derive(Clone, Copy, Debug)]
pub(super) enum Bound {
    /// A ball.
    Ball { center: DVec3, radius: f64 },
    /// A plane's positive side, which ends at the plane (world space).
    HalfSpace(HalfSpace),
}

impl Bound {
    pub(super) fn is_plane(&self) -> bool {
        matches!(self, Bound::HalfSpace(_))
    }

    /// The bound of `inst`: a plane's half-space, else the ball of the
    /// shape's [`distance_bound`](Shape::distance_bound) around its
    /// position (a rotation about the position keeps it).
    pub(super) fn of(inst: &Instance<Shape>) -> Bound {
        match (inst.half_space(), inst.shape.distance_bound()) {
            (Some(h), _) => Bound::HalfSpace(h),
            (None, Some(radius)) => Bound::Ball { center: inst.position, radius },
            (None, None) => unreachable!("only planes are unbounded"),
        }
    }

    /// Where the active rays of the packet can come within `margin` of
    /// this bound: from `enter` (the earliest t of any ray) to `leave` (the
    /// latest), or `None` if none does before its `t_max`. A ray at a t
    /// outside that stretch is outside the bound, and its next step cannot
    /// cross into it if it ends before `enter`.
    #[inline(always)]
    pub(super) fn span<L: Packet>(&self, rays: &Rays<L>, margin: f64) -> Option<(Span, L)> {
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
            Bound::HalfSpace(h) => {
                let n = Vec3::<L>::of(h.normal);
                let above = h.height(o, margin);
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
pub(super) fn inlined<F>(f: F) -> F {
    f
}

/// Whether some active lane at `p` is within `best` (plus `slack`) of the
/// box: a ball inside it may be nearer than `best`.
#[inline(always)]
pub(super) fn box_may_be_nearer<L: Packet>(b: &Aabb, p: Vec3<L>, best: L, slack: f64, active: L::Mask) -> bool {
    let e = Vec3::new(outside(b.lo.x, b.hi.x, p.x), outside(b.lo.y, b.hi.y, p.y), outside(b.lo.z, b.hi.z, p.z));
    let r = best.max(L::of(0.0)) + L::of(slack);
    (active & e.length_squared().le(r * r)).any()
}

/// How far `x` lies outside `[lo, hi]` (0 inside).
#[inline(always)]
fn outside<L: Packet>(lo: f64, hi: f64, x: L) -> L {
    (L::of(lo) - x).max(x - L::of(hi)).max(L::of(0.0))
}

/// A box around the active rays of a packet from their origins to their
/// `t_max` (which must be finite; the margin of the tests that use it
/// covers the rounding of the end points).
#[inline(always)]
pub(super) fn segment_box<L: Packet>(rays: &Rays<L>) -> Aabb {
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
pub(super) struct Slabs<L: Packet> {
    inv: Vec3<L>,
}

impl<L: Packet> Slabs<L> {
    #[inline(always)]
    pub(super) fn new(rays: &Rays<L>) -> Self {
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
    pub(super) fn reach(&self, rays: &Rays<L>, b: &Aabb, margin: f64) -> bool {
        let m = DVec3::splat(margin);
        let t1 = (Vec3::<L>::of(b.lo - m) - rays.o).mul_elem(self.inv);
        let t2 = (Vec3::<L>::of(b.hi + m) - rays.o).mul_elem(self.inv);
        // The slabs' overlap, clipped to [0, t_max]: one compare.
        let near = t1.x.min(t2.x).max(t1.y.min(t2.y)).max(t1.z.min(t2.z)).max(L::of(0.0));
        let far = t1.x.max(t2.x).min(t1.y.max(t2.y)).min(t1.z.max(t2.z)).min(rays.t_max);
        (rays.active & near.le(far)).any()
    }
}

/// The stretch of t over which some ray of a packet is within an object's
/// bound (kept in both precisions: the march compares them with its
/// lanes at every step).
#[derive(Clone, Copy, Debug)]
pub(super) struct Span {
    pub(super) enter: Constant,
    pub(super) leave: Constant,
}

impl Span {
    pub(super) const ALWAYS: Span = Span { enter: Constant::new(0.0), leave: Constant::new(f64::INFINITY) };
}
