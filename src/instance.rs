//! An object placed in the world: a shape and the transform into its frame.

use crate::real::Real;
use crate::rotation::RotationConvention;
use crate::scene::Object;
use crate::sdf::Sdf;
use crate::vector::Vec3;
use glam::{DMat3, DVec3};

/// A shape `S` at `position`, rotated: its distance at a world point p is
/// `S(to_local · (p − position))`. Rotations keep distances, so this is
/// exact wherever `S` is.
#[derive(Clone, Debug)]
pub struct Instance<S> {
    pub shape: S,
    pub position: DVec3,
    pub to_local: DMat3,
}

impl<S: Sdf> Instance<S> {
    pub fn new(shape: S, object: &Object, convention: RotationConvention) -> Self {
        Instance { shape, position: object.position, to_local: convention.world_to_local(object.rotation) }
    }

    #[inline(always)]
    pub fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        self.shape.distance((p - Vec3::of(self.position)).transform(&self.to_local))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Material;
    use crate::sdf::{Cuboid, Shape};

    #[test]
    fn translated_and_rotated_box() {
        let half = DVec3::new(2.0, 0.5, 0.5);
        let object = Object {
            shape: Shape::Box(Cuboid { half_extents: half }),
            position: DVec3::new(10.0, 0.0, 0.0),
            rotation: DVec3::new(0.0, 0.0, 90.0),
            material: Material { color: DVec3::ONE, reflection: 0.0, shininess: 1.0 },
        };
        let inst = Instance::new(Cuboid { half_extents: half }, &object, RotationConvention::Course);
        // Rotated 90° about z the long axis points along world y.
        let d = |x: f64, y: f64, z: f64| inst.distance(Vec3::new(x, y, z));
        assert!((d(10.0, 2.0, 0.0)).abs() < 1e-12);
        assert!((d(10.0, 3.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((d(12.0, 0.0, 0.0) - 1.5).abs() < 1e-12);
        assert!((d(10.0, 0.0, 0.0) + 0.5).abs() < 1e-12);
    }
}
