//! How the `rotation` angles of the scene format turn into matrices.
//!
//! Angles (α, β, γ) are degrees about x, y and z; Rx, Ry, Rz are the standard
//! right-handed rotation matrices. Two conventions exist:
//!
//! * [`RotationConvention::Course`] (the default) takes a world point to an
//!   object's local frame by `p_local = Rz(γ)·Ry(−β)·Rx(α)·(p − position)`.
//!   It is the one convention (of 48 candidates) that reproduces the course's
//!   sample images, and it applies to the camera too.
//! * [`RotationConvention::Sphere`] is what the C++ SPHERE tracer did:
//!   `p_local = (Rz(γ)·Ry(β)·Rx(α))ᵀ·(p − position)`, and the camera
//!   rotation is ignored. Use it to compare images with SPHERE's.

use glam::{DMat3, DVec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RotationConvention {
    #[default]
    Course,
    Sphere,
}

impl RotationConvention {
    pub const NAMES: [&'static str; 2] = ["course", "sphere"];

    pub fn name(self) -> &'static str {
        match self {
            RotationConvention::Course => "course",
            RotationConvention::Sphere => "sphere",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "course" => Some(RotationConvention::Course),
            "sphere" => Some(RotationConvention::Sphere),
            _ => None,
        }
    }

    /// The matrix that takes world offsets (p − position) of an object into
    /// its local frame.
    pub fn world_to_local(self, degrees: DVec3) -> DMat3 {
        let r = degrees * (std::f64::consts::PI / 180.0);
        match self {
            RotationConvention::Course => {
                DMat3::from_rotation_z(r.z) * DMat3::from_rotation_y(-r.y) * DMat3::from_rotation_x(r.x)
            }
            RotationConvention::Sphere => {
                (DMat3::from_rotation_z(r.z) * DMat3::from_rotation_y(r.y) * DMat3::from_rotation_x(r.x)).transpose()
            }
        }
    }

    /// The matrix that takes camera-frame directions into the world.
    pub fn camera_to_world(self, degrees: DVec3) -> DMat3 {
        match self {
            RotationConvention::Course => self.world_to_local(degrees).transpose(),
            RotationConvention::Sphere => DMat3::IDENTITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: DVec3, b: DVec3) {
        assert!((a - b).length() < 1e-12, "{a} != {b}");
    }

    // Rotation matrices written out by hand (row-major), independent of glam.
    fn rx(a: f64) -> [[f64; 3]; 3] {
        let (s, c) = a.to_radians().sin_cos();
        [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    }
    fn ry(a: f64) -> [[f64; 3]; 3] {
        let (s, c) = a.to_radians().sin_cos();
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    }
    fn rz(a: f64) -> [[f64; 3]; 3] {
        let (s, c) = a.to_radians().sin_cos();
        [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    }
    fn apply(m: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        let row = |i: usize| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
        [row(0), row(1), row(2)]
    }
    fn apply_t(m: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        let col = |j: usize| m[0][j] * v[0] + m[1][j] * v[1] + m[2][j] * v[2];
        [col(0), col(1), col(2)]
    }

    #[test]
    fn single_axis_examples_worked_by_hand() {
        let c = RotationConvention::Course;
        let s = RotationConvention::Sphere;
        // γ = 90 about z: course sends world +x to local +y, SPHERE to −y.
        assert_close(c.world_to_local(DVec3::new(0.0, 0.0, 90.0)) * DVec3::X, DVec3::Y);
        assert_close(s.world_to_local(DVec3::new(0.0, 0.0, 90.0)) * DVec3::X, -DVec3::Y);
        // α = 90 about x: course sends world +y to local +z, SPHERE to −z.
        assert_close(c.world_to_local(DVec3::new(90.0, 0.0, 0.0)) * DVec3::Y, DVec3::Z);
        assert_close(s.world_to_local(DVec3::new(90.0, 0.0, 0.0)) * DVec3::Y, -DVec3::Z);
        // β = 90 about y: both send world +x to local +z.
        assert_close(c.world_to_local(DVec3::new(0.0, 90.0, 0.0)) * DVec3::X, DVec3::Z);
        assert_close(s.world_to_local(DVec3::new(0.0, 90.0, 0.0)) * DVec3::X, DVec3::Z);
    }

    #[test]
    fn composite_rotation_matches_hand_products() {
        let angles = [30.0, -30.0, -30.0];
        let v = [0.3, -1.2, 2.5];
        let course = apply(rz(angles[2]), apply(ry(-angles[1]), apply(rx(angles[0]), v)));
        let sphere = apply_t(rx(angles[0]), apply_t(ry(angles[1]), apply_t(rz(angles[2]), v)));
        let a = DVec3::from_array(angles);
        let p = DVec3::from_array(v);
        assert_close(RotationConvention::Course.world_to_local(a) * p, DVec3::from_array(course));
        assert_close(RotationConvention::Sphere.world_to_local(a) * p, DVec3::from_array(sphere));
        // The two conventions really differ here.
        assert!((DVec3::from_array(course) - DVec3::from_array(sphere)).length() > 0.1);
    }

    #[test]
    fn camera_is_the_inverse_of_the_object_transform() {
        let a = DVec3::new(10.0, 20.0, 30.0);
        let m = RotationConvention::Course.world_to_local(a) * RotationConvention::Course.camera_to_world(a);
        assert!((m - DMat3::IDENTITY).abs().to_cols_array().iter().all(|&x| x < 1e-12));
        assert_eq!(RotationConvention::Sphere.camera_to_world(a), DMat3::IDENTITY);
    }
}
