//! Signed distance functions, one shape per file.
//!
//! A shape is plain data (its parameters, in its own local frame); its SDF is
//! written once, generic over [`Real`], so the same formula runs in `f64`,
//! `f32`, on SIMD lanes and under flop counting. Distances are negative
//! inside, positive outside, and never larger than the true distance to the
//! surface (exact for every kind but the Mandelbulb, whose estimator is a
//! bound in practice, see `mandelbulb.rs`).

mod box_frame;
mod cone;
mod cuboid;
mod mandelbulb;
mod octahedron;
mod plane;
mod sphere;
mod torus;

pub use box_frame::BoxFrame;
pub use cone::Cone;
pub use cuboid::Cuboid;
pub use mandelbulb::Mandelbulb;
pub use octahedron::Octahedron;
pub use plane::{HalfSpace, Plane};
pub use sphere::Sphere;
pub use torus::Torus;

use crate::real::Real;
use crate::vector::Vec3;

/// A shape in its local frame that knows its signed distance.
pub trait Sdf {
    /// Signed distance from `p` (local coordinates) to the surface.
    fn distance<R: Real>(&self, p: Vec3<R>) -> R;

    /// The gradient of [`Sdf::distance`] (local frame) where it is the same
    /// everywhere, as for a plane: normals then need no differences, which
    /// for a plane far from the origin cancel most of their digits (its
    /// distance is a difference of two terms as large as |p|).
    fn constant_gradient(&self) -> Option<glam::DVec3> {
        None
    }

    /// For a plane whose normal is a coordinate axis (±1 in one component,
    /// 0 in the others), that axis: its distance is then one coordinate
    /// less the displacement (see [`AxisPlane`]).
    fn axis_plane(&self) -> Option<AxisPlane> {
        None
    }

    /// For a plane, the half-space on its positive side (local frame): its
    /// distance is the height above it.
    fn half_space(&self) -> Option<HalfSpace> {
        None
    }
}

/// A plane with a coordinate axis for its normal: distance
/// `sign · p[axis] − displacement`, the same value as the dot product
/// (whose other terms are products with zero) without its five operations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPlane {
    pub axis: usize,
    pub negative: bool,
    pub displacement: f64,
}

/// The kinds of shape a scene can hold, with their parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere(Sphere),
    Plane(Plane),
    Box(Cuboid),
    Torus(Torus),
    Cone(Cone),
    Octahedron(Octahedron),
    BoxFrame(BoxFrame),
    Mandelbulb(Mandelbulb),
}

/// The name of each kind as the scene format spells it, in a fixed order.
pub const KINDS: [&str; 8] = ["sphere", "plane", "box", "torus", "cone", "octahedron", "boxframe", "mandelbulb"];

impl Shape {
    /// The kind's name as the scene format spells it.
    pub fn kind(&self) -> &'static str {
        KINDS[self.kind_index()]
    }

    /// Position of the kind in [`KINDS`].
    pub fn kind_index(&self) -> usize {
        match self {
            Shape::Sphere(_) => 0,
            Shape::Plane(_) => 1,
            Shape::Box(_) => 2,
            Shape::Torus(_) => 3,
            Shape::Cone(_) => 4,
            Shape::Octahedron(_) => 5,
            Shape::BoxFrame(_) => 6,
            Shape::Mandelbulb(_) => 7,
        }
    }

    /// Whether the SDF changes no faster than the point moves,
    /// |d(p) − d(q)| ≤ |p − q|: true of every exact distance, false of the
    /// Mandelbulb's estimator, which can fall faster (found by
    /// tests/properties.rs). What relies on it: the closest-object cache
    /// (the bound on the other objects), over-relaxed steps (the overlap
    /// test of unbounding spheres), and exact culling's lines in t below a
    /// distance. Where a scene has a shape without it, those step aside.
    pub fn is_lipschitz(&self) -> bool {
        !matches!(self, Shape::Mandelbulb(_))
    }

    /// Whether the shape is convex: it lies on one side of the plane
    /// tangent to it at any point of its surface, so a ray that leaves the
    /// surface outward never meets it again (culling leaves it out of such
    /// a ray's distances). The torus, the box frame and the Mandelbulb are
    /// not.
    pub fn is_convex(&self) -> bool {
        matches!(self, Shape::Sphere(_) | Shape::Plane(_) | Shape::Box(_) | Shape::Cone(_) | Shape::Octahedron(_))
    }

    /// Whether the shape lies behind the plane tangent to it at the surface
    /// point nearest `p` (local frame, `p` on or near the surface): a ray
    /// that leaves the surface there outward never meets it again, and
    /// culling leaves it out of such a ray's distances. Everywhere on a
    /// convex shape; on the torus's outer half
    /// ([`Torus::lies_behind_tangent_plane`]); nowhere on the box frame and
    /// the Mandelbulb.
    pub fn lies_behind_tangent_plane(&self, p: glam::DVec3) -> bool {
        match self {
            Shape::Torus(t) => t.lies_behind_tangent_plane(p),
            _ => self.is_convex(),
        }
    }

    /// Radius of a ball around the local origin outside of which the SDF
    /// is at least the distance to that ball (what culling needs of a
    /// bound), or `None` for the unbounded plane. For the exact shapes it is
    /// [`Shape::bounding_radius`]; the Mandelbulb's estimator returns the
    /// distance to its ball only beyond [`Mandelbulb::BOUND_MARGIN`] more.
    pub fn distance_bound(&self) -> Option<f64> {
        match self {
            Shape::Mandelbulb(m) => Some(m.bound_radius() + Mandelbulb::BOUND_MARGIN),
            _ => self.bounding_radius(),
        }
    }

    /// The largest length among the shape's parameters: its bounding
    /// radius (which no radius, extent or height exceeds), or a plane's
    /// distance from the origin. What the magnitude check of a scene
    /// (`Scene::largest_magnitude`) compares with the precision's limit.
    pub fn extent(&self) -> f64 {
        match self {
            Shape::Plane(p) => p.displacement.abs(),
            _ => self.bounding_radius().expect("every kind but the plane is bounded"),
        }
    }

    /// Radius of a sphere around the local origin that holds the whole shape,
    /// or `None` for the unbounded plane.
    pub fn bounding_radius(&self) -> Option<f64> {
        match self {
            Shape::Sphere(s) => Some(s.radius),
            Shape::Plane(_) => None,
            Shape::Box(b) => Some(b.half_extents.length()),
            Shape::Torus(t) => Some(t.ring_radius + t.tube_radius),
            Shape::Cone(c) => Some(c.bottom_radius.max(c.top_radius).hypot(c.half_height)),
            Shape::Octahedron(o) => Some(o.size),
            Shape::BoxFrame(b) => Some(b.half_extents.length()),
            Shape::Mandelbulb(m) => Some(m.bound_radius()),
        }
    }
}

impl Sdf for Shape {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        match self {
            Shape::Sphere(s) => s.distance(p),
            Shape::Plane(s) => s.distance(p),
            Shape::Box(s) => s.distance(p),
            Shape::Torus(s) => s.distance(p),
            Shape::Cone(s) => s.distance(p),
            Shape::Octahedron(s) => s.distance(p),
            Shape::BoxFrame(s) => s.distance(p),
            Shape::Mandelbulb(s) => s.distance(p),
        }
    }

    fn constant_gradient(&self) -> Option<glam::DVec3> {
        match self {
            Shape::Plane(s) => s.constant_gradient(),
            _ => None,
        }
    }

    fn axis_plane(&self) -> Option<AxisPlane> {
        match self {
            Shape::Plane(s) => s.axis_plane(),
            _ => None,
        }
    }

    fn half_space(&self) -> Option<HalfSpace> {
        match self {
            Shape::Plane(s) => s.half_space(),
            _ => None,
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::Sdf;
    use crate::vector::Vec3;

    pub fn d(s: &impl Sdf, x: f64, y: f64, z: f64) -> f64 {
        s.distance(Vec3::new(x, y, z))
    }

    pub fn d32(s: &impl Sdf, x: f32, y: f32, z: f32) -> f32 {
        s.distance(Vec3::new(x, y, z))
    }

    pub fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} != {b}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// One of every kind, none of them a ball.
    fn every_kind() -> [Shape; 8] {
        [
            Shape::Sphere(Sphere { radius: 0.7 }),
            Shape::Plane(Plane { normal: DVec3::Y, displacement: -7.0 }),
            Shape::Box(Cuboid { half_extents: DVec3::new(0.5, 1.0, 0.25) }),
            Shape::Torus(Torus { ring_radius: 1.0, tube_radius: 0.25 }),
            Shape::Cone(Cone { bottom_radius: 0.6, top_radius: 0.2, half_height: 0.8 }),
            Shape::Octahedron(Octahedron { size: 0.9 }),
            Shape::BoxFrame(BoxFrame { half_extents: DVec3::new(1.0, 0.6, 0.8), thickness: 0.1 }),
            Shape::Mandelbulb(Mandelbulb::default()),
        ]
    }

    /// Points at radius `r` in 200 directions spread over the sphere, the
    /// six axes among them.
    fn around(r: f64) -> impl Iterator<Item = DVec3> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let spiral = (0..194).map(move |i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / 194.0;
            let (s, c) = (golden * i as f64).sin_cos();
            DVec3::new(c, 0.0, s) * (1.0 - y * y).sqrt() + DVec3::Y * y
        });
        let axes = [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z];
        axes.into_iter().chain(spiral).map(move |d| d * r)
    }

    /// What culling and the scene checks take from a shape, held against
    /// its SDF: the bounding ball holds the shape (outside it the distance
    /// is positive); outside the distance bound's ball the distance is at
    /// least the distance to that ball; the extent is the bounding radius
    /// or a plane's distance from the origin; only the Mandelbulb is not
    /// 1-Lipschitz; only a plane along an axis has the axis form.
    #[test]
    fn a_shapes_bounds_hold_against_its_distance() {
        for shape in every_kind() {
            let kind = shape.kind();
            let d = |p: DVec3| shape.distance(Vec3::<f64>::of(p));
            assert_eq!(shape.is_lipschitz(), kind != "mandelbulb", "{kind}");
            assert_eq!(shape.axis_plane().is_some(), kind == "plane", "{kind}");
            let Some(radius) = shape.bounding_radius() else {
                assert_eq!((kind, shape.extent(), shape.distance_bound()), ("plane", 7.0, None));
                continue;
            };
            assert_eq!(shape.extent(), radius, "{kind}");
            for scale in [1.001, 1.1, 1.5, 2.0, 4.0] {
                for p in around(radius * scale) {
                    assert!(d(p) > 0.0, "{kind}: the ball of radius {radius} does not hold {p} ({})", d(p));
                }
            }
            let bound = shape.distance_bound().expect("bounded");
            for scale in [1.001, 1.05, 1.2, 1.5, 2.0, 4.0] {
                for p in around(bound * scale) {
                    let to_ball = p.length() - bound;
                    assert!(d(p) >= to_ball * (1.0 - 1e-12), "{kind}: {} at {p}, {to_ball} from the bound", d(p));
                }
            }
        }
    }
}
