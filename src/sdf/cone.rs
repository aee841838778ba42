use super::Sdf;
use crate::real::Real;
use crate::vector::Vec3;

/// A capped cone (a frustum) along the local y axis: radius `bottom_radius` at
/// y = −`half_height`, `top_radius` at y = +`half_height`, flat caps.
/// The scene format gives it as `params: [r_bottom, r_top, half_height]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    pub bottom_radius: f64,
    pub top_radius: f64,
    pub half_height: f64,
}

impl Sdf for Cone {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        // The cone is a solid of revolution: work in the half-plane
        // (rho, y) with rho the distance from the axis. Its cross-section is
        // the trapezoid with corners (0,−h), (rb,−h), (rt,h), (0,h).
        let zero = R::of(0.0);
        let h = R::of(self.half_height);
        let rb = R::of(self.bottom_radius);
        let rt = R::of(self.top_radius);
        let rho = (p.x.sq() + p.z.sq()).sqrt();
        let y = p.y;

        // Offset from the nearer cap segment (the cap on p's side of y = 0).
        let cap_radius = R::select(y.lt(zero), rb, rt);
        let cap_dx = rho - rho.min(cap_radius);
        let cap_dy = y.abs() - h;

        // Offset from the slanted side: the segment from the top rim (rt, h)
        // down to the bottom rim (rb, −h), with p projected onto it.
        let (side_x, side_y) = (rb - rt, -(h + h)); // top rim -> bottom rim
        let (to_p_x, to_p_y) = (rho - rt, y - h);
        let along = ((to_p_x * side_x + to_p_y * side_y) / (side_x.sq() + side_y.sq())).clamp(zero, R::of(1.0));
        let side_dx = to_p_x - side_x * along;
        let side_dy = to_p_y - side_y * along;

        // Inside when p lies between the caps and on the axis side of the
        // slanted edge's line.
        let inside = side_dx.lt(zero) & cap_dy.lt(zero);
        let dist = (cap_dx.sq() + cap_dy.sq()).min(side_dx.sq() + side_dy.sq()).sqrt();
        R::select(inside, -dist, dist)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    fn cone() -> Cone {
        Cone { bottom_radius: 1.0, top_radius: 0.5, half_height: 1.0 }
    }

    #[test]
    fn caps_and_axis() {
        let s = cone();
        close(d(&s, 0.0, 1.0, 0.0), 0.0);
        close(d(&s, 0.0, -1.0, 0.0), 0.0);
        close(d(&s, 0.0, 3.0, 0.0), 2.0);
        close(d(&s, 0.0, -1.5, 0.0), 0.5);
        // Inside near the top cap, far from the side.
        close(d(&s, 0.0, 0.9, 0.0), -0.1);
        // Above the top cap off the axis (nearer the cap than the rim), and
        // inside under it.
        close(d(&s, 0.3, 1.5, 0.0), 0.5);
        close(d(&s, 0.0, 0.9, 0.2), -0.1);
        // Off the bottom rim diagonally, below the bottom cap.
        close(d(&s, 2.0, -2.0, 0.0), 2f64.sqrt());
    }

    #[test]
    fn slanted_side() {
        let s = cone();
        // At y = 0 the radius is 0.75; the side's outward normal is
        // (2, 0.5)/|(2, 0.5)| in (rho, y), so the distance from rho = 0.75 + t
        // along the rho axis is t·cos(angle) = t·2/sqrt(4.25).
        close(d(&s, 0.75, 0.0, 0.0), 0.0);
        close(d(&s, 0.0, 0.0, 1.75), 2.0 / 4.25f64.sqrt());
        assert!(d(&s, 0.7, 0.0, 0.0) < 0.0);
        // The order of the parameters matters: a wider top is another shape.
        let flipped = Cone { bottom_radius: 0.5, top_radius: 1.0, half_height: 1.0 };
        close(d(&flipped, 0.9, 0.9, 0.0), -(0.975 - 0.9) * 2.0 / 4.25f64.sqrt());
        assert!(d(&s, 0.9, 0.9, 0.0) > 0.0);
    }
}
