//! An object placed in the world: a shape and the transform into its frame.

use crate::real::{Constant, Constants, Real};
use crate::rotation::RotationConvention;
use crate::scene::Object;
use crate::sdf::{AxisPlane, HalfSpace, Sdf};
use crate::vector::Vec3;
use glam::{DMat3, DVec3};

/// A shape `S` at `position`, rotated: its distance at a world point p is
/// `S(to_local · (p − position))`. Rotations keep distances, so this is
/// exact wherever `S` is.
#[derive(Clone, Debug)]
pub struct Instance<S> {
    pub shape: S,
    pub position: DVec3,
    /// `None` when the rotation is the identity and is skipped.
    pub to_local: Option<DMat3>,
    /// `position` and the rows of `to_local` as the distance reads them
    /// (see [`Constants`]).
    offset: Constants<3>,
    rows: Option<[Constants<3>; 3]>,
    /// Specialized, for an unrotated plane with an axis for its normal: the
    /// axis, its sign and the displacement ([`AxisPlane`]).
    axis: Option<(usize, bool, Constant)>,
}

impl<S: Sdf> Instance<S> {
    /// Always applies the rotation matrix, even the identity (the baseline's
    /// way: no special cases).
    pub fn new(shape: S, object: &Object, convention: RotationConvention) -> Self {
        Instance::placed(shape, object.position, Some(convention.world_to_local(object.rotation)))
    }

    /// Skips the rotation of objects whose rotation is exactly the identity.
    pub fn skipping_identity(shape: S, object: &Object, convention: RotationConvention) -> Self {
        let m = convention.world_to_local(object.rotation);
        let mut inst = Instance::placed(shape, object.position, (m != DMat3::IDENTITY).then_some(m));
        if inst.rows.is_none() {
            inst.axis = inst
                .shape
                .axis_plane()
                .map(|AxisPlane { axis, negative, displacement }| (axis, negative, Constant::new(displacement)));
        }
        inst
    }

    /// Whether the distance takes the cheap form of an axis-aligned plane.
    pub fn is_axis_plane(&self) -> bool {
        self.axis.is_some()
    }

    fn placed(shape: S, position: DVec3, to_local: Option<DMat3>) -> Self {
        let c = |v: DVec3| Constants::new(v.to_array());
        Instance {
            shape,
            position,
            to_local,
            offset: c(position),
            // Row i of the matrix is (x_axis[i], y_axis[i], z_axis[i]).
            rows: to_local.map(|m| [0, 1, 2].map(|i| c(m.row(i)))),
            axis: None,
        }
    }

    #[inline(always)]
    pub fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        let o = &self.offset;
        let q = p - Vec3::new(o.get(0), o.get(1), o.get(2));
        match &self.rows {
            // As `Vec3::transform`, term by term.
            // A function, not a closure: LLVM left a closure here out of
            // line in the f32 kernels, where it then ran without their
            // vector instructions (a call per rotated object per step).
            Some(rows) => self.shape.distance(Vec3::new(row(q, &rows[0]), row(q, &rows[1]), row(q, &rows[2]))),
            None => match self.axis {
                Some((axis, negative, displacement)) => {
                    let along = [q.x, q.y, q.z][axis];
                    (if negative { -along } else { along }) - R::constant(displacement)
                }
                None => self.shape.distance(q),
            },
        }
    }

    /// For a plane, its positive side in the world frame:
    /// `sdf(p) = n · M(p − c) − h = (Mᵀn) · p − ((Mᵀn) · c + h)`.
    pub fn half_space(&self) -> Option<HalfSpace> {
        let local = self.shape.half_space()?;
        let normal = self.to_local.map_or(local.normal, |m| m.transpose() * local.normal);
        Some(HalfSpace { normal, offset: normal.dot(self.position) + local.offset })
    }

    /// The world-frame gradient of [`Instance::distance`] where it is
    /// constant ([`Sdf::constant_gradient`]): the local one rotated back
    /// (the transpose of `to_local`).
    pub fn constant_gradient(&self) -> Option<DVec3> {
        let g = self.shape.constant_gradient()?;
        Some(match &self.to_local {
            Some(m) => m.transpose() * g,
            None => g,
        })
    }
}

impl Instance<crate::sdf::Shape> {
    /// [`Shape::lies_behind_tangent_plane`](crate::sdf::Shape::lies_behind_tangent_plane)
    /// at the world point `p`.
    pub fn lies_behind_tangent_plane(&self, p: DVec3) -> bool {
        let q = p - self.position;
        self.shape.lies_behind_tangent_plane(self.to_local.map_or(q, |m| m * q))
    }
}

/// One row of a rotation matrix times `q`.
#[inline(always)]
fn row<R: Real>(q: Vec3<R>, r: &Constants<3>) -> R {
    q.x * r.get(0) + q.y * r.get(1) + q.z * r.get(2)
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
        let skipping = Instance::skipping_identity(Cuboid { half_extents: half }, &object, RotationConvention::Course);
        assert!(skipping.to_local.is_some(), "a real rotation is kept");
        let unrotated = Object { rotation: DVec3::ZERO, ..object.clone() };
        let plain = Instance::skipping_identity(Cuboid { half_extents: half }, &unrotated, RotationConvention::Course);
        assert!(plain.to_local.is_none());
        assert!((plain.distance(Vec3::new(13.0, 0.0, 0.0)) - 1.0).abs() < 1e-12);
        // Rotated 90° about z the long axis points along world y.
        let d = |x: f64, y: f64, z: f64| inst.distance(Vec3::new(x, y, z));
        assert!((d(10.0, 2.0, 0.0)).abs() < 1e-12);
        assert!((d(10.0, 3.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((d(12.0, 0.0, 0.0) - 1.5).abs() < 1e-12);
        assert!((d(10.0, 0.0, 0.0) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_cheap_axis_plane_is_the_full_formula() {
        use crate::sdf::Plane;
        for (normal, rotation, cheap) in [
            (DVec3::Y, DVec3::ZERO, true),
            (-DVec3::X, DVec3::ZERO, true),
            (DVec3::Z, DVec3::ZERO, true),
            (DVec3::Y, DVec3::new(0.0, 0.0, 30.0), false),
            (DVec3::new(0.0, 1.0, -0.1).normalize(), DVec3::ZERO, false),
        ] {
            let plane = Plane { normal, displacement: -3.25 };
            let object = Object {
                shape: Shape::Plane(plane.clone()),
                position: DVec3::new(1.5, -30.0, 7.0),
                rotation,
                material: Material { color: DVec3::ONE, reflection: 0.0, shininess: 1.0 },
            };
            let full = Instance::new(plane.clone(), &object, RotationConvention::Course);
            let special = Instance::skipping_identity(plane, &object, RotationConvention::Course);
            assert_eq!(special.is_axis_plane(), cheap, "normal {normal} rotation {rotation}");
            let mut rng = crate::rng::Rng::new(7);
            for _ in 0..1000 {
                let p = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 200.0 - 100.0;
                let (a, b) = (full.distance(Vec3::<f64>::of(p)), special.distance(Vec3::<f64>::of(p)));
                if cheap {
                    assert_eq!(a, b, "f64 at {p}");
                    let (a, b) = (full.distance(Vec3::<f32>::of(p)), special.distance(Vec3::<f32>::of(p)));
                    assert_eq!(a, b, "f32 at {p}");
                } else {
                    assert!((a - b).abs() < 1e-12, "f64 at {p}: {a} against {b}");
                }
            }
        }
    }

    #[test]
    fn a_rotated_planes_constant_gradient_is_its_distances_gradient() {
        use crate::sdf::Plane;
        let normal = DVec3::new(0.3, -0.5, 0.8).normalize();
        let plane = Plane { normal, displacement: -2.0 };
        let object = Object {
            shape: Shape::Plane(plane.clone()),
            position: DVec3::new(1.0, -4.0, 7.0),
            rotation: DVec3::new(31.0, -67.0, 120.0),
            material: Material { color: DVec3::ONE, reflection: 0.0, shininess: 1.0 },
        };
        let inst = Instance::new(plane, &object, RotationConvention::Course);
        let g = inst.constant_gradient().expect("a plane's gradient is constant");
        let (p, h) = (DVec3::new(0.4, 2.0, -3.0), 1e-5);
        let d = |q: DVec3| inst.distance(Vec3::<f64>::of(q));
        let diff = DVec3::new(
            d(p + DVec3::X * h) - d(p - DVec3::X * h),
            d(p + DVec3::Y * h) - d(p - DVec3::Y * h),
            d(p + DVec3::Z * h) - d(p - DVec3::Z * h),
        ) / (2.0 * h);
        assert!((g - diff).length() < 1e-9, "{g} against {diff}");
        assert!((g - normal).length() > 0.1, "the rotation is applied");
        let cube = Instance::new(Cuboid { half_extents: DVec3::ONE }, &object, RotationConvention::Course);
        assert!(cube.constant_gradient().is_none());
    }
}
