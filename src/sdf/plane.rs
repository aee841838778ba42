use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// The plane `normal · p = displacement`; `normal` is unit length (the scene
/// loader normalises it). Positive on the side the normal points to.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub normal: glam::DVec3,
    pub displacement: f64,
}

impl Sdf for Plane {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        p.dot(Vec3::of(self.normal)) - R::of(self.displacement)
    }

    fn constant_gradient(&self) -> Option<glam::DVec3> {
        Some(self.normal)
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
    fn tilted() {
        let n = glam::DVec3::new(1.0, 1.0, 0.0).normalize();
        let s = Plane { normal: n, displacement: 0.0 };
        close(d(&s, 1.0, 1.0, 0.0), 2f64.sqrt());
        close(d(&s, 1.0, -1.0, 9.0), 0.0);
    }
}
