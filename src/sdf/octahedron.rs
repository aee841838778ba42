use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// The regular octahedron |x| + |y| + |z| = `size` (its vertices lie on the
/// axes at distance `size`). Exact distance, not the cheap bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Octahedron {
    pub size: f64,
}

impl Sdf for Octahedron {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        // Fold into the positive octant, where the face is x + y + z = s.
        let s = R::of(self.size);
        let p = p.abs();
        let m = p.x + p.y + p.z - s; // √3 × signed distance to the face plane
        let three = R::of(3.0);
        // The projection of p onto the face plane is p − (m/3)(1,1,1); it
        // leaves the face triangle exactly where a coordinate turns negative,
        // i.e. where 3·p_i < m. Then the nearest point lies on the edge in the
        // plane p_i = 0. Rotate that coordinate into first place.
        let out_x = (three * p.x).lt(m);
        let out_y = (three * p.y).lt(m);
        let out_z = (three * p.z).lt(m);
        let q = Vec3::select(out_x, p, Vec3::select(out_y, Vec3::new(p.y, p.z, p.x), Vec3::new(p.z, p.x, p.y)));
        // Nearest point on the edge from (0, s, 0) to (0, 0, s): (0, s − k, k).
        let k = (R::of(0.5) * (q.z - q.y + s)).clamp(R::of(0.0), s);
        let to_edge = Vec3::new(q.x, q.y - s + k, q.z - k).length();
        R::select(out_x | out_y | out_z, to_edge, m * R::of(1.0 / 3f64.sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn vertices_faces_edges_inside() {
        let s = Octahedron { size: 1.0 };
        close(d(&s, 1.0, 0.0, 0.0), 0.0);
        close(d(&s, 0.0, -3.0, 0.0), 2.0);
        // Beyond the face centre along its normal.
        let c = 1.0 / 3.0;
        close(d(&s, c + 0.1, c + 0.1, c + 0.1), 0.3 / 3f64.sqrt());
        // Beside the edge midpoint (0.5, 0.5, 0), outward in the xy plane.
        close(d(&s, 1.0, 1.0, 0.0), 0.5f64.sqrt());
        // The centre is 1/√3 inside every face.
        close(d(&s, 0.0, 0.0, 0.0), -1.0 / 3f64.sqrt());
        // Exact, not the bound (|x|+|y|+|z|−s)/√3, far from a vertex.
        close(d(&s, 5.0, 0.0, 0.0), 4.0);
    }
}
