use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// A sphere of `radius` around the local origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    pub radius: f64,
}

impl Sdf for Sphere {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        p.length() - R::of(self.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn on_inside_outside() {
        let s = Sphere { radius: 2.0 };
        close(d(&s, 2.0, 0.0, 0.0), 0.0);
        close(d(&s, 0.0, 0.0, 0.0), -2.0);
        close(d(&s, 0.0, 3.0, 4.0), 3.0);
        assert!((d32(&s, 0.0, 3.0, 4.0) - 3.0).abs() < 1e-6);
    }
}
