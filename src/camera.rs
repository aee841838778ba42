//! The pinhole camera: pixel positions to world-space ray directions.
//!
//! The camera looks along +z of its frame, +y up, +x to the right of the
//! image. Film position (u, v) is in pixels, u to the right from the left
//! edge, v down from the top edge; pixel (i, j) covers [i, i+1] × [j, j+1]
//! and its centre is (i + 0.5, j + 0.5). Before rotation, the ray through
//! (u, v) has direction
//! ((2u/W − 1)·tan(fov/2)·W/H, (1 − 2v/H)·tan(fov/2), 1), normalised.

use crate::real::Real;
use crate::rotation::RotationConvention;
use crate::scene::CameraSpec;
use crate::vector::Vec3;
use glam::{DMat3, DVec3};

#[derive(Clone, Debug)]
pub struct Camera {
    pub origin: DVec3,
    to_world: DMat3,
    /// x = u·scale_x − offset_x, y = offset_y − v·scale_y (strength-reduced
    /// form of the formula above).
    scale_x: f64,
    offset_x: f64,
    scale_y: f64,
    offset_y: f64,
}

impl Camera {
    pub fn new(spec: &CameraSpec, convention: RotationConvention, width: u32, height: u32) -> Camera {
        let tan_half = (spec.fov.to_radians() * 0.5).tan();
        let aspect = width as f64 / height as f64;
        Camera {
            origin: spec.position,
            to_world: convention.camera_to_world(spec.rotation),
            scale_x: 2.0 * tan_half * aspect / width as f64,
            offset_x: tan_half * aspect,
            scale_y: 2.0 * tan_half / height as f64,
            offset_y: tan_half,
        }
    }

    /// Unit world-space direction of the ray through film position (u, v).
    #[inline(always)]
    pub fn direction<R: Real>(&self, u: R, v: R) -> Vec3<R> {
        let x = u * R::of(self.scale_x) - R::of(self.offset_x);
        let y = R::of(self.offset_y) - v * R::of(self.scale_y);
        Vec3::new(x, y, R::of(1.0)).transform(&self.to_world).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(fov: f64, rotation: DVec3) -> CameraSpec {
        CameraSpec { fov, position: DVec3::new(1.0, 2.0, 3.0), rotation }
    }

    fn dir(c: &Camera, u: f64, v: f64) -> DVec3 {
        c.direction(u, v).to_glam()
    }

    #[test]
    fn centre_and_corners() {
        let c = Camera::new(&spec(90.0, DVec3::ZERO), RotationConvention::Course, 200, 100);
        assert!((dir(&c, 100.0, 50.0) - DVec3::Z).length() < 1e-12);
        // tan(45°) = 1; aspect 2: the top-left film corner is (−2, 1, 1).
        let top_left = DVec3::new(-2.0, 1.0, 1.0).normalize();
        assert!((dir(&c, 0.0, 0.0) - top_left).length() < 1e-12);
        let bottom_right = DVec3::new(2.0, -1.0, 1.0).normalize();
        assert!((dir(&c, 200.0, 100.0) - bottom_right).length() < 1e-12);
        // Pixels are 4/200 = 0.02 wide and 2/100 = 0.02 high on the film at z = 1;
        // pixel (0, 0)'s centre is half of that in from the corner.
        let first = DVec3::new(-2.0 + 0.01, 1.0 - 0.01, 1.0).normalize();
        assert!((dir(&c, 0.5, 0.5) - first).length() < 1e-12);
        assert!((c.direction(0.5f32, 0.5f32).x as f64 - first.x).abs() < 1e-6);
    }

    #[test]
    fn rotation_turns_the_view() {
        // Course convention: world = Rx(−α)·Ry(β)·Rz(−γ)·local, and
        // Ry(90°)·(0, 0, 1) = (1, 0, 0): a yaw of 90° looks along +x.
        let c = Camera::new(&spec(60.0, DVec3::new(0.0, 90.0, 0.0)), RotationConvention::Course, 10, 10);
        assert!((dir(&c, 5.0, 5.0) - DVec3::X).length() < 1e-12);
        // SPHERE ignores the camera rotation.
        let s = Camera::new(&spec(60.0, DVec3::new(0.0, 90.0, 0.0)), RotationConvention::Sphere, 10, 10);
        assert!((dir(&s, 5.0, 5.0) - DVec3::Z).length() < 1e-12);
    }
}
