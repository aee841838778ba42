use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;
use glam::DVec3;

/// A torus around the local y axis: a ring of radius `ring_radius` (r1) in the
/// xz-plane, swept by a tube of radius `tube_radius` (r2).
#[derive(Clone, Debug, PartialEq)]
pub struct Torus {
    pub ring_radius: f64,
    pub tube_radius: f64,
}

/// How far off the rim (the top and bottom circles of the tube, where its
/// normal is parallel to the axis) a surface point must be for
/// [`Torus::lies_behind_tangent_plane`]: the radial part of its normal at
/// least this (about 6° of the tube's circle).
const RIM_MARGIN: f64 = 0.1;

impl Torus {
    /// Whether the torus lies behind the plane tangent to it at the surface
    /// point nearest `p` (local frame, `p` on or near the surface), so that
    /// a ray leaving there outward never meets it again: on the outer half
    /// of the tube, where its normal points away from the axis.
    ///
    /// Why: in a plane through the axis the tube is a disk of radius r
    /// around (R, 0), in coordinates (ρ, y) (distance from the axis,
    /// height). At the surface point q with normal n = (cos α, sin α) in
    /// that plane, cos α ≥ 0, any point x of the torus, at (ρ', y') in its
    /// own plane, has x·n ≤ ρ' cos α + y' sin α (the radial directions
    /// differ, ρ' ≥ 0, cos α ≥ 0), at most the disk's support in direction
    /// (cos α, sin α), R cos α + r, which is q·n. On the inner half (cos α
    /// < 0) the ring's far side is in front of the plane.
    ///
    /// With a margin at the rim ([`RIM_MARGIN`]): there the far side of the
    /// ring lies only just behind the plane, and the shading's normal (a
    /// difference of distances) is tilted by roundoff, most in f32.
    pub fn lies_behind_tangent_plane(&self, p: DVec3) -> bool {
        // The surface point nearest p is on the line from the ring's point
        // nearest p through p: its normal has radial part radial / |(radial, y)|.
        // radial ≥ m·|(radial, y)|, squared (no libm hypot: this runs for
        // every hit on a torus).
        let radial = (p.x * p.x + p.z * p.z).sqrt() - self.ring_radius;
        let m2 = RIM_MARGIN * RIM_MARGIN;
        radial >= 0.0 && radial * radial * (1.0 - m2) >= m2 * p.y * p.y
    }
}

impl Sdf for Torus {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        // Distance from p to the ring (a circle), minus the tube radius.
        let radial = (p.x.sq() + p.z.sq()).sqrt() - R::of(self.ring_radius);
        (radial.sq() + p.y.sq()).sqrt() - R::of(self.tube_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn on_inside_outside() {
        let s = Torus { ring_radius: 2.0, tube_radius: 0.5 };
        close(d(&s, 2.5, 0.0, 0.0), 0.0);
        close(d(&s, 0.0, 0.0, -1.5), 0.0);
        close(d(&s, 2.0, 0.0, 0.0), -0.5);
        close(d(&s, 0.0, 0.0, 0.0), 1.5);
        close(d(&s, 0.0, 3.0, 2.0), 2.5);
    }

    /// The first point along the ray from `o` in direction `d` (unit) where
    /// the torus's distance falls below 1e-9, sphere traced in f64, if any
    /// before `t_max`.
    fn hit(s: &Torus, o: DVec3, d: DVec3, t_max: f64) -> Option<f64> {
        let mut t = 0.0;
        while t < t_max {
            let dist = s.distance(Vec3::<f64>::of(o + d * t));
            if dist < 1e-9 {
                return Some(t);
            }
            t += dist;
        }
        None
    }

    /// Rays leaving the outer half of the tube outward never meet the torus
    /// again, and some leaving the inner half do (so the rule is not a
    /// property of every surface point). Checked by sphere tracing rays
    /// from surface points all round the tube, in directions all over the
    /// outer hemisphere, for a thin and a fat torus and one whose tube
    /// crosses the axis.
    #[test]
    fn only_the_outer_half_of_the_tube_is_left_for_good() {
        let mut rng = crate::rng::Rng::new(24);
        for s in [
            Torus { ring_radius: 2.0, tube_radius: 0.5 },
            Torus { ring_radius: 1.0, tube_radius: 0.9 },
            Torus { ring_radius: 0.4, tube_radius: 0.6 },
        ] {
            let (mut outer, mut inner, mut inner_met) = (0, 0, 0);
            for _ in 0..20_000 {
                // A surface point: around the ring by phi, around the tube by alpha.
                let (phi, alpha) = (rng.next_f64() * std::f64::consts::TAU, rng.next_f64() * std::f64::consts::TAU);
                let radial = DVec3::new(phi.cos(), 0.0, phi.sin());
                let n = radial * alpha.cos() + DVec3::Y * alpha.sin();
                let q = radial * s.ring_radius + n * s.tube_radius;
                if s.distance(Vec3::<f64>::of(q)).abs() > 1e-9 {
                    continue; // the spindle torus's tube inside the other side of itself
                }
                // A direction in the hemisphere of n, and a start just off the surface.
                let d = loop {
                    let v = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 2.0 - 1.0;
                    if v.length_squared() <= 1.0 && v.dot(n) > 1e-3 {
                        break v.normalize();
                    }
                };
                let o = q + n * 1e-6;
                let met = hit(&s, o, d, 10.0).is_some();
                if s.lies_behind_tangent_plane(q) {
                    outer += 1;
                    assert!(!met, "{s:?}: a ray from {q} along {d} meets the torus again");
                    assert!(alpha.cos() >= RIM_MARGIN - 1e-9, "{s:?}: {q} is on the inner half");
                } else {
                    inner += 1;
                    inner_met += met as u32;
                }
            }
            assert!(outer > 5_000 && inner > 5_000, "{s:?}: {outer} outer, {inner} inner points");
            assert!(
                inner_met > inner / 50,
                "{s:?}: only {inner_met} of {inner} rays from the inner half meet it again"
            );
        }
    }
}
