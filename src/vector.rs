//! A 3-vector generic over [`Real`], for the formulas that run on every
//! number type. Scene set-up code that only ever runs in `f64` uses glam.

use crate::real::Real;
use std::ops::{Add, Mul, Neg, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3<R> {
    pub x: R,
    pub y: R,
    pub z: R,
}

impl<R: Real> Vec3<R> {
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        Vec3 { x, y, z }
    }

    /// A constant vector (in every lane).
    #[inline(always)]
    pub fn of(v: glam::DVec3) -> Self {
        Vec3::new(R::of(v.x), R::of(v.y), R::of(v.z))
    }

    #[inline(always)]
    pub fn splat(v: R) -> Self {
        Vec3::new(v, v, v)
    }

    #[inline(always)]
    pub fn zero() -> Self {
        Vec3::splat(R::of(0.0))
    }

    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Vec3::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }

    #[inline(always)]
    pub fn length_squared(self) -> R {
        self.dot(self)
    }

    #[inline(always)]
    pub fn length(self) -> R {
        self.dot(self).sqrt()
    }

    #[inline(always)]
    pub fn normalize(self) -> Self {
        self * (R::of(1.0) / self.length())
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        Vec3::new(self.x.abs(), self.y.abs(), self.z.abs())
    }

    /// Component-wise maximum with a scalar.
    #[inline(always)]
    pub fn max_scalar(self, s: R) -> Self {
        Vec3::new(self.x.max(s), self.y.max(s), self.z.max(s))
    }

    #[inline(always)]
    pub fn max_element(self) -> R {
        self.x.max(self.y.max(self.z))
    }

    #[inline(always)]
    pub fn mul_elem(self, o: Self) -> Self {
        Vec3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }

    /// Mirror `self` (pointing at the surface) about the normal `n`.
    #[inline(always)]
    pub fn reflect(self, n: Self) -> Self {
        self - n * (R::of(2.0) * self.dot(n))
    }

    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(m: R::Mask, a: Self, b: Self) -> Self {
        Vec3::new(R::select(m, a.x, b.x), R::select(m, a.y, b.y), R::select(m, a.z, b.z))
    }

    /// Multiply by a constant row-major 3×3 matrix.
    #[inline(always)]
    pub fn transform(self, m: &glam::DMat3) -> Self {
        // glam stores columns; row i of the matrix is (x_axis[i], y_axis[i], z_axis[i]).
        let (c0, c1, c2) = (m.x_axis, m.y_axis, m.z_axis);
        Vec3::new(
            self.x * R::of(c0.x) + self.y * R::of(c1.x) + self.z * R::of(c2.x),
            self.x * R::of(c0.y) + self.y * R::of(c1.y) + self.z * R::of(c2.y),
            self.x * R::of(c0.z) + self.y * R::of(c1.z) + self.z * R::of(c2.z),
        )
    }
}

impl<R: Real> Add for Vec3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<R: Real> Sub for Vec3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<R: Real> Mul<R> for Vec3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: R) -> Self {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

impl<R: Real> Neg for Vec3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

impl Vec3<f64> {
    pub fn to_glam(self) -> glam::DVec3 {
        glam::DVec3::new(self.x, self.y, self.z)
    }
}
