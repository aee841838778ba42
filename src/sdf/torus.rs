use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// A torus around the local y axis: a ring of radius `ring_radius` (r1) in the
/// xz-plane, swept by a tube of radius `tube_radius` (r2).
#[derive(Clone, Debug, PartialEq)]
pub struct Torus {
    pub ring_radius: f64,
    pub tube_radius: f64,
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
}
