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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::Real;
    use crate::simd::Lanes;

    type L4 = Lanes<f64, 4>;

    /// One ray as a packet of one lane.
    fn ray(o: [f64; 3], d: [f64; 3], t_max: f64) -> Rays<f64> {
        Rays { o: Vec3::of(DVec3::from(o)), d: Vec3::of(DVec3::from(d).normalize()), t_max, active: true }
    }

    /// Four rays from `o[i]` along `d[i]`, the last `inactive` of them off.
    fn rays4(o: [[f64; 3]; 4], d: [[f64; 3]; 4], t_max: f64, inactive: usize) -> Rays<L4> {
        let d = d.map(|d| DVec3::from(d).normalize());
        let lanes = |f: &dyn Fn(usize) -> f64| L4::from_fn(f);
        Rays {
            o: Vec3::new(lanes(&|i| o[i][0]), lanes(&|i| o[i][1]), lanes(&|i| o[i][2])),
            d: Vec3::new(lanes(&|i| d[i].x), lanes(&|i| d[i].y), lanes(&|i| d[i].z)),
            t_max: L4::of(t_max),
            active: L4::mask_from_fn(|i| i < 4 - inactive),
        }
    }

    fn ends(s: Option<(Span, f64)>) -> Option<(f64, f64, f64)> {
        s.map(|(s, enter)| (s.enter.wide(), s.leave.wide(), enter))
    }

    /// A ball inflated by the margin is entered and left where the ray
    /// meets that sphere (by hand: 10 ∓ √2 here), from 0 for a ray that
    /// starts inside, and not at all by a ray that misses it, points away
    /// or ends before it.
    #[test]
    fn a_ball_is_spanned_between_where_a_ray_meets_it_inflated() {
        let ball = Bound::Ball { center: DVec3::new(10.0, 0.5, 0.0), radius: 1.0 };
        let h = 2f64.sqrt();
        assert_eq!(ends(ball.span(&ray([0.0; 3], [1.0, 0.0, 0.0], 100.0), 0.5)), Some((10.0 - h, 10.0 + h, 10.0 - h)));
        // Ends past the entry (10 − √2 ≈ 8.6) but before the closest approach.
        assert!(ball.span(&ray([0.0; 3], [1.0, 0.0, 0.0], 9.0), 0.5).is_some());
        assert!(ball.span(&ray([0.0; 3], [1.0, 0.0, 0.0], 8.0), 0.5).is_none(), "ends before it");
        assert!(ball.span(&ray([0.0; 3], [-1.0, 0.0, 0.0], 100.0), 0.5).is_none(), "points away");
        assert!(ball.span(&ray([0.0, 2.0, 0.0], [1.0, 0.0, 0.0], 100.0), 0.4).is_none(), "passes 1.5 from the centre");
        assert!(ball.span(&ray([0.0, 0.5, 0.0], [1.0, 0.0, 0.0], 100.0), 0.0).is_some(), "through the centre");
        // From inside, with the centre behind (b < 0, b² ≤ disc): from 0 to
        // where it leaves, 2 − 1 = 1 along x.
        let inside = ray([11.0, 0.5, 0.0], [1.0, 0.0, 0.0], 100.0);
        assert_eq!(ends(ball.span(&inside, 1.0)), Some((0.0, 1.0, 0.0)));
        // Tangent to the inflated ball: reached, with enter = leave.
        assert_eq!(ends(ball.span(&ray([0.0, 2.0, 0.0], [1.0, 0.0, 0.0], 100.0), 0.5)), Some((10.0, 10.0, 10.0)));
    }

    /// A half-space with a margin is the slab above the plane up to the
    /// margin: entered where a falling ray reaches its top, left where a
    /// rising ray inside it does; rays above it going up, or ending first,
    /// never reach it.
    #[test]
    fn a_half_space_is_spanned_by_its_slab() {
        let floor = Bound::HalfSpace(HalfSpace { normal: DVec3::Y, offset: -1.0 });
        assert!(floor.is_plane() && !Bound::Ball { center: DVec3::ZERO, radius: 1.0 }.is_plane());
        // From y = 5 down: the slab's top is y = −1 + 0.5, 5.5 below.
        let down = ray([0.0, 5.0, 0.0], [0.0, -1.0, 0.0], 100.0);
        assert_eq!(ends(floor.span(&down, 0.5)), Some((5.5, f64::INFINITY, 5.5)));
        // At 45°, √2 times as far.
        let slant = ray([0.0, 5.0, 0.0], [1.0, -1.0, 0.0], 100.0);
        let (enter, _, _) = ends(floor.span(&slant, 0.5)).unwrap();
        assert!((enter - 5.5 * 2f64.sqrt()).abs() < 1e-12, "{enter}");
        assert!(floor.span(&down, 0.5).is_some());
        assert!(floor.span(&ray([0.0, 5.0, 0.0], [0.0, -1.0, 0.0], 5.4), 0.5).is_none(), "ends above it");
        assert!(floor.span(&ray([0.0, 5.0, 0.0], [0.0, -1.0, 0.0], 5.5), 0.5).is_some(), "ends on its top");
        assert!(floor.span(&ray([0.0, 5.0, 0.0], [0.0, 1.0, 0.0], 100.0), 0.5).is_none(), "rises");
        assert!(floor.span(&ray([0.0, 5.0, 0.0], [1.0, 0.0, 0.0], 100.0), 0.5).is_none(), "level");
        // Inside the slab (y = −0.8, the top at −0.5): from 0; rising, it
        // leaves after 0.3; level or falling, never.
        let up = ray([0.0, -0.8, 0.0], [0.0, 1.0, 0.0], 100.0);
        let (enter, leave, _) = ends(floor.span(&up, 0.5)).unwrap();
        assert_eq!(enter, 0.0);
        assert!((leave - 0.3).abs() < 1e-12, "{leave}");
        // At 45°, √2 times as long.
        let (_, leave, _) = ends(floor.span(&ray([0.0, -0.8, 0.0], [1.0, 1.0, 0.0], 100.0), 0.5)).unwrap();
        assert!((leave - 0.3 * 2f64.sqrt()).abs() < 1e-12, "{leave}");
        assert_eq!(
            ends(floor.span(&ray([0.0, -0.8, 0.0], [1.0, 0.0, 0.0], 1.0), 0.5)),
            Some((0.0, f64::INFINITY, 0.0))
        );
        assert_eq!(
            ends(floor.span(&ray([0.0, -0.8, 0.0], [0.0, -1.0, 0.0], 1.0), 0.5)),
            Some((0.0, f64::INFINITY, 0.0))
        );
    }

    /// A packet's span runs from its earliest entry to its latest exit over
    /// the rays that reach the bound; the lanes' entries are +∞ for rays
    /// that do not, and inactive rays count for nothing.
    #[test]
    fn a_packets_span_covers_the_rays_that_reach_the_bound() {
        let ball = Bound::Ball { center: DVec3::new(10.0, 0.0, 0.0), radius: 1.0 };
        let x = [1.0, 0.0, 0.0];
        // Rays along x from x = 0, 2, −3 (reaching) and y = 5 (missing).
        let o = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [-3.0, 0.0, 0.0], [0.0, 5.0, 0.0]];
        let (span, enter) = ball.span(&rays4(o, [x; 4], 100.0, 0), 0.0).unwrap();
        assert_eq!((span.enter.wide(), span.leave.wide()), (7.0, 14.0));
        assert_eq!(enter.0, [9.0, 7.0, 12.0, f64::INFINITY]);
        // The ray from −3 switched off: the latest exit is 11.
        let (span, enter) = ball.span(&rays4(o, [x; 4], 100.0, 2), 0.0).unwrap();
        assert_eq!((span.enter.wide(), span.leave.wide()), (7.0, 11.0));
        assert_eq!(enter.0, [9.0, 7.0, f64::INFINITY, f64::INFINITY]);
        // Only the missing ray active (the other three off): none.
        let miss = rays4([o[3], o[0], o[1], o[2]], [x; 4], 100.0, 3);
        assert!(ball.span(&miss, 0.0).is_none());
        let plane = Bound::HalfSpace(HalfSpace { normal: DVec3::Y, offset: 0.0 });
        let down = [0.0, -1.0, 0.0];
        let o = [[0.0, 2.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.5, 0.0], [0.0, 9.0, 0.0]];
        let (span, enter) = plane.span(&rays4(o, [down, down, [0.0, 1.0, 0.0], down], 100.0, 1), 1.0).unwrap();
        // The rising ray at 0.5 is inside the slab and leaves it after 0.5.
        assert_eq!((span.enter.wide(), span.leave.wide()), (0.0, f64::INFINITY));
        assert_eq!(enter.0, [1.0, 2.0, 0.0, f64::INFINITY]);
        let (span, _) = plane.span(&rays4(o, [down, down, [0.0, 1.0, 0.0], down], 100.0, 2), 1.0).unwrap();
        assert_eq!((span.enter.wide(), span.leave.wide()), (1.0, f64::INFINITY));
        let rising = [0.0, 1.0, 0.0];
        let (span, _) = plane.span(&rays4(o, [rising, rising, rising, down], 100.0, 1), 1.0).unwrap();
        assert_eq!((span.enter.wide(), span.leave.wide()), (0.0, 0.5));
    }

    /// A box may hold something nearer than `best` for a point within
    /// `best` plus the slack of it (a negative `best` counts as 0).
    #[test]
    fn a_box_is_near_within_the_best_distance_and_the_slack() {
        let b = Aabb { lo: DVec3::ZERO, hi: DVec3::new(1.0, 2.0, 3.0) };
        let at = |x, y, z| Vec3::<f64>::of(DVec3::new(x, y, z));
        for (p, best, near) in [
            (at(3.0, 1.0, 1.0), 1.5, true),
            (at(3.0, 1.0, 1.0), 1.4, false),
            (at(-2.0, 1.0, 1.0), 1.5, true),
            (at(-2.0, 1.0, 1.0), 1.4, false),
            (at(0.5, 4.0, 1.0), 1.5, true),
            (at(0.5, 4.0, 1.0), 1.4, false),
            (at(0.5, 1.0, 5.0), 1.5, true),
            (at(0.5, 1.0, -2.1), 1.5, false),
            // Off a corner: √(1² + 1² + 1²) ≈ 1.73 away.
            (at(2.0, 3.0, 4.0), 1.24, true),
            (at(2.0, 3.0, 4.0), 1.22, false),
            (at(0.5, 1.0, 1.0), -4.0, true),
            (at(1.4, 1.0, 1.0), -4.0, true),
            (at(1.6, 1.0, 1.0), -4.0, false),
        ] {
            assert_eq!(box_may_be_nearer(&b, p, best, 0.5, true), near, "{p:?} within {best}");
        }
        assert!(!box_may_be_nearer(&b, at(0.5, 1.0, 1.0), 1.0, 0.5, false), "an inactive lane");
        let (x, y, z) = (L4::from_fn(|i| [0.5, 9.0, 9.0, 9.0][i]), L4::of(1.0), L4::of(1.0));
        assert!(box_may_be_nearer(&b, Vec3::new(x, y, z), L4::of(0.0), 0.5, L4::mask_from_fn(|i| i == 0)));
        assert!(!box_may_be_nearer(&b, Vec3::new(x, y, z), L4::of(0.0), 0.5, L4::mask_from_fn(|i| i > 0)));
    }

    /// The box around the active rays' segments from origin to end.
    #[test]
    fn a_segment_box_holds_the_active_segments() {
        let b = segment_box(&Rays {
            o: Vec3::of(DVec3::new(1.0, 2.0, 3.0)),
            d: Vec3::of(DVec3::new(1.0, -1.0, 0.5)),
            t_max: 2.0,
            active: true,
        });
        assert_eq!((b.lo, b.hi), (DVec3::new(1.0, 0.0, 3.0), DVec3::new(3.0, 2.0, 4.0)));
        let o = [[0.0, 0.0, 0.0], [5.0, -1.0, 2.0], [-4.0, 3.0, 1.0], [100.0, 100.0, 100.0]];
        let rays = rays4(o, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 1.0, 1.0]], 2.0, 1);
        let b = segment_box(&rays);
        assert_eq!((b.lo, b.hi), (DVec3::new(-4.0, -1.0, -1.0), DVec3::new(5.0, 3.0, 2.0)));
    }

    /// The slab test: a ray reaches a box inflated by the margin where its
    /// stretch inside every slab overlaps [0, t_max]; rays along an axis
    /// (zero components) are tested as well.
    #[test]
    fn slabs_find_the_rays_that_pass_within_the_margin_of_a_box() {
        let b = Aabb { lo: DVec3::new(5.0, 0.0, 0.0), hi: DVec3::new(6.0, 1.0, 1.0) };
        let reach = |r: Rays<f64>, margin| Slabs::new(&r).reach(&r, &b, margin);
        let along = |y, t_max| ray([0.0, y, 0.5], [1.0, 0.0, 0.0], t_max);
        assert!(reach(along(0.5, 100.0), 0.0));
        assert!(!reach(along(0.5, 4.0), 0.5), "ends 0.5 short of the margin");
        assert!(reach(along(0.5, 4.0), 1.5));
        assert!(!reach(along(1.3, 100.0), 0.25), "passes 0.3 above");
        assert!(reach(along(1.3, 100.0), 0.35));
        assert!(!reach(along(-0.3, 100.0), 0.25), "passes 0.3 below");
        assert!(reach(along(-0.3, 100.0), 0.35));
        assert!(!reach(ray([7.0, 0.5, 0.5], [1.0, 0.0, 0.0], 100.0), 0.5), "behind");
        assert!(reach(ray([5.5, 0.5, 0.5], [1.0, 0.0, 0.0], 100.0), 0.0), "from inside");
        assert!(reach(ray([5.5, 0.5, 0.5], [-1.0, 0.0, 0.0], 1.0), 0.0), "from inside, backwards");
        assert!(reach(ray([5.5, 8.0, 0.5], [0.0, -1.0, 0.0], 100.0), 0.0), "down the y axis");
        assert!(!reach(ray([5.5, 8.0, 0.5], [0.0, 1.0, 0.0], 100.0), 0.0), "up the y axis");
        assert!(!reach(ray([5.5, 8.0, 2.5], [0.0, -1.0, 0.0], 100.0), 1.0), "beside it, down the y axis");
        assert!(reach(ray([5.5, 0.5, -3.0], [0.0, 0.0, 1.0], 100.0), 0.0), "along z");
        assert!(reach(ray([0.0, -5.0, 0.5], [1.0, 1.0, 0.0], 100.0), 0.0), "diagonal");
        assert!(!reach(ray([0.0, -7.0, 0.5], [1.0, 1.0, 0.0], 100.0), 0.0), "diagonal, below");
        let r = Rays { active: false, ..along(0.5, 100.0) };
        assert!(!Slabs::new(&r).reach(&r, &b, 0.0), "inactive");
        let o = [[0.0, 9.0, 0.5], [0.0, 0.5, 0.5], [0.0, -9.0, 0.5], [0.0, 0.5, 0.5]];
        let x = [1.0, 0.0, 0.0];
        let four = rays4(o, [x, x, x, x], 100.0, 0);
        assert!(Slabs::new(&four).reach(&four, &b, 0.0));
        let off = Rays { active: L4::mask_from_fn(|i| i != 1 && i != 3), ..four };
        assert!(!Slabs::new(&off).reach(&off, &b, 0.0), "only the missing rays active");
    }
}
