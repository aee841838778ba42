use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// An axis-aligned box (kind `box`) centred on the local origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Cuboid {
    /// Half the side lengths.
    pub half_extents: glam::DVec3,
}

impl Sdf for Cuboid {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        // Per axis, how far p lies beyond the slab of the box (negative inside).
        let q = p.abs() - Vec3::of(self.half_extents);
        let zero = R::of(0.0);
        // Outside: distance to the nearest point of the box, from the axes on
        // which p is out. Inside: the (negative) distance to the nearest face.
        q.max_scalar(zero).length() + q.max_element().min(zero)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn faces_edges_corners_inside() {
        let s = Cuboid { half_extents: glam::DVec3::new(1.0, 2.0, 3.0) };
        close(d(&s, 1.0, 0.0, 0.0), 0.0);
        close(d(&s, 0.0, 0.0, 5.0), 2.0);
        close(d(&s, 2.0, 3.0, 0.0), 2f64.sqrt());
        close(d(&s, 2.0, 3.0, 4.0), 3f64.sqrt());
        close(d(&s, 0.0, 0.0, 0.0), -1.0);
        close(d(&s, 0.5, 1.8, 0.0), -0.2);
    }
}
