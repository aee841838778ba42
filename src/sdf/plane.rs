use super::{AxisPlane, Sdf};
use crate::real::Real;
use crate::vector::Vec3;

/// The plane `normal · p = displacement`; `normal` is unit length (the scene
/// loader normalises it). Positive on the side the normal points to.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub normal: glam::DVec3,
    pub displacement: f64,
}

/// The half-space `normal · p ≥ offset` (`normal` of unit length): a
/// plane's positive side, in the frame its normal and offset are given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    pub normal: glam::DVec3,
    pub offset: f64,
}

impl HalfSpace {
    /// `normal · p − (offset + lift)`: the height of `p` above the plane
    /// raised by `lift` (its signed distance for `lift` 0), in the number
    /// type of `p`. The one place this difference is written: the plane's
    /// SDF, bounds, culling margins and the plane tree all use it.
    #[inline(always)]
    pub fn height<R: Real>(&self, p: Vec3<R>, lift: f64) -> R {
        p.dot(Vec3::of(self.normal)) - R::of(self.offset + lift)
    }
}

impl Sdf for Plane {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        HalfSpace { normal: self.normal, offset: self.displacement }.height(p, 0.0)
    }

    fn constant_gradient(&self) -> Option<glam::DVec3> {
        Some(self.normal)
    }

    fn axis_plane(&self) -> Option<AxisPlane> {
        let n = self.normal.to_array();
        let axis = n.iter().position(|c| c.abs() == 1.0)?;
        let others_zero = n.iter().enumerate().all(|(i, &c)| i == axis || c == 0.0);
        others_zero.then_some(AxisPlane { axis, negative: n[axis] < 0.0, displacement: self.displacement })
    }

    fn half_space(&self) -> Option<HalfSpace> {
        Some(HalfSpace { normal: self.normal, offset: self.displacement })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn floor_at_minus_three() {
        let s = Plane { normal: glam::DVec3::Y, displacement: -3.0 };
        close(d(&s, 5.0, -3.0, 7.0), 0.0);
        close(d(&s, 0.0, 0.0, 0.0), 3.0);
        close(d(&s, 1.0, -4.0, 0.0), -1.0);
    }

    #[test]
    fn axis_planes_are_found_and_others_not() {
        let plane = |x: f64, y: f64, z: f64| Plane { normal: glam::DVec3::new(x, y, z), displacement: 2.0 };
        let found = plane(0.0, -1.0, 0.0).axis_plane().expect("an axis");
        assert_eq!((found.axis, found.negative, found.displacement), (1, true, 2.0));
        assert_eq!(plane(0.0, 0.0, 1.0).axis_plane().map(|a| (a.axis, a.negative)), Some((2, false)));
        let tilted = glam::DVec3::new(0.0, 1.0, -0.1).normalize();
        assert_eq!(plane(tilted.x, tilted.y, tilted.z).axis_plane(), None);
    }

    #[test]
    fn tilted() {
        let n = glam::DVec3::new(1.0, 1.0, 0.0).normalize();
        let s = Plane { normal: n, displacement: 0.0 };
        close(d(&s, 1.0, 1.0, 0.0), 2f64.sqrt());
        close(d(&s, 1.0, -1.0, 9.0), 0.0);
    }
}
