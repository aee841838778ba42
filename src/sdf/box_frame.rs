use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// The twelve edges of a box (kind `boxframe`): bars of square cross-section
/// `thickness` wide, running along the edges inside the box of half sizes
/// `half_extents`.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxFrame {
    pub half_extents: glam::DVec3,
    pub thickness: f64,
}

impl Sdf for BoxFrame {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        let e = R::of(0.5 * self.thickness); // half the bar width
        // Fold into one octant: o is p relative to the box corner there.
        let o = p.abs() - Vec3::of(self.half_extents);
        // A bar along an axis fills |o| ≤ … : across the bar, its square
        // cross-section is centred at −e on the two other axes.
        let a = Vec3::new((o.x + e).abs() - e, (o.y + e).abs() - e, (o.z + e).abs() - e);
        // Each bar is a box: along its own axis the bound is the box face
        // (o), across it the square (a). Distance to a box from its slab
        // offsets, as in `Cuboid`.
        let along_x = bar(Vec3::new(o.x, a.y, a.z));
        let along_y = bar(Vec3::new(a.x, o.y, a.z));
        let along_z = bar(Vec3::new(a.x, a.y, o.z));
        along_x.min(along_y).min(along_z)
    }
}

/// The distance to a box from its slab offsets `q`. A function, not a
/// closure: a closure here was left out of line in the SIMD kernels, and
/// ran there without their vector instructions.
#[inline(always)]
fn bar<R: Real>(q: Vec3<R>) -> R {
    q.max_scalar(R::of(0.0)).length() + q.max_element().min(R::of(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn bars_hole_and_outside() {
        let s = BoxFrame { half_extents: glam::DVec3::new(1.0, 1.0, 1.0), thickness: 0.2 };
        // On the outer face of the bar along x at y = z = 1.
        close(d(&s, 0.0, 1.0, 0.95), 0.0);
        // Centre of that bar: 0.1 inside.
        close(d(&s, 0.0, 0.9, 0.9), -0.1);
        // The same on the bars along y and z (each is across x for the other two).
        close(d(&s, 0.95, 0.0, 1.0), 0.0);
        close(d(&s, 0.9, 0.0, 0.9), -0.1);
        close(d(&s, 1.0, 0.95, 0.0), 0.0);
        close(d(&s, 0.9, 0.9, 0.0), -0.1);
        // Centre of the box: to the nearest bar corner (0.8, 0.8) in two axes.
        close(d(&s, 0.0, 0.0, 0.0), (2.0 * 0.8f64 * 0.8).sqrt());
        // Centre of a face opening: distance to the inner bar faces.
        close(d(&s, 0.0, 0.0, 1.0), 0.8);
        // Outside, straight out from a corner.
        close(d(&s, 2.0, 2.0, 2.0), 3f64.sqrt());
    }
}
