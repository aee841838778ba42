//! The shading model, written once for every number type. Each formula here
//! is stated in `docs/shading.md`; change both together.

use crate::real::{Real, power};
use crate::vector::Vec3;

/// How shadow rays are traced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shadows {
    /// No shadow rays: every light reaches every surface facing it.
    None,
    /// A shadow ray that hits anything before the light blocks it fully.
    Hard,
    /// Íñigo Quílez's penumbra estimate min(1, k·d/t) along the shadow ray.
    Soft { k: f64 },
}

/// The penumbra factor k of soft shadows when none is given.
pub const DEFAULT_SOFT_K: f64 = 16.0;

/// How a point light's emission falls off with the distance r to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Falloff {
    /// Irradiance = emission.
    None,
    /// Irradiance = emission / r.
    Linear,
    /// Irradiance = emission / (4π r²): a point source of power `emission`.
    Quadratic,
}

impl Falloff {
    pub const NAMES: [&'static str; 3] = ["none", "linear", "quadratic"];

    pub fn name(self) -> &'static str {
        match self {
            Falloff::None => "none",
            Falloff::Linear => "linear",
            Falloff::Quadratic => "quadratic",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "none" => Some(Falloff::None),
            "linear" => Some(Falloff::Linear),
            "quadratic" => Some(Falloff::Quadratic),
            _ => None,
        }
    }
}

/// Irradiance scale of a point light at distance `r` (before the cosine).
#[inline(always)]
pub fn falloff<R: Real>(falloff: Falloff, r: R) -> R {
    match falloff {
        Falloff::None => R::of(1.0),
        Falloff::Linear => R::of(1.0) / r,
        Falloff::Quadratic => R::of(1.0 / (4.0 * std::f64::consts::PI)) / (r * r),
    }
}

/// Phong's diffuse + specular response to one light, per unit of the
/// light's irradiance, for unit normal `n`, unit direction to the light `l`
/// and unit direction to the viewer `v`. Zero for a light behind the surface.
/// `specular: None` leaves out the specular term, which is what a
/// coefficient of 0 gives (0 · (r·v)^shininess is 0: r·v is clamped to
/// [0, 1]), without its power.
#[inline(always)]
pub fn phong<R: Real>(
    n: Vec3<R>,
    l: Vec3<R>,
    v: Vec3<R>,
    albedo: Vec3<R>,
    specular: Option<R>,
    shininess: R,
) -> Vec3<R> {
    let zero = R::of(0.0);
    let n_dot_l = n.dot(l);
    let facing = n_dot_l.gt(zero);
    let highlight = match specular {
        Some(specular) => {
            // Mirror direction of the light about n: 2(n·l)n − l.
            let r = n * (R::of(2.0) * n_dot_l) - l;
            specular * power(r.dot(v).max(zero), shininess)
        }
        None => zero,
    };
    let response = albedo * n_dot_l + Vec3::splat(highlight);
    Vec3::select(facing, response, Vec3::zero())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each falloff's name reads back as that falloff, the names are
    /// [`Falloff::NAMES`] in order, and any other name is none of them.
    #[test]
    fn falloff_names_read_back() {
        let all = [Falloff::None, Falloff::Linear, Falloff::Quadratic];
        for (f, name) in all.into_iter().zip(Falloff::NAMES) {
            assert_eq!(f.name(), name);
            assert_eq!(Falloff::from_name(name), Some(f), "{name}");
        }
        for other in ["", "Linear", "cubic", "quadratic "] {
            assert_eq!(Falloff::from_name(other), None, "{other:?}");
        }
    }

    #[test]
    fn phong_terms() {
        let n = Vec3::new(0.0, 1.0, 0.0);
        let albedo = Vec3::new(0.5, 0.25, 1.0);
        // Light straight above, viewer straight above: cosine 1, highlight 1.
        let c = phong(n, n, n, albedo, Some(0.5), 10.0);
        assert_eq!(c, Vec3::new(1.0, 0.75, 1.5));
        // Light behind the surface: nothing.
        let c = phong(n, -n, n, albedo, Some(0.5), 10.0);
        assert_eq!(c, Vec3::zero());
        // Light at 60° from the normal, viewer on the mirror side.
        let l = Vec3::new(3f64.sqrt() / 2.0, 0.5, 0.0);
        let v = Vec3::new(-(3f64.sqrt()) / 2.0, 0.5, 0.0);
        let c = phong(n, l, v, albedo, Some(1.0), 2.0);
        // Without the specular term: exactly a coefficient of 0.
        assert_eq!(phong(n, l, v, albedo, None, 2.0), phong(n, l, v, albedo, Some(0.0), 2.0));
        assert_ne!(phong(n, l, v, albedo, None, 2.0), c);
        assert!((c.x - (0.25 + 1.0)).abs() < 1e-12);
        // Viewer straight above, light at 60°: the mirror direction
        // (−√3/2, 1/2, 0) makes r·v = 1/2, so the highlight is
        // specular · (1/2)^shininess (every value exact in binary): an exponent
        // or a mirror formula changed by a little shows here, as it cannot
        // at r·v = 1.
        let c = phong(n, l, n, albedo, Some(1.0), 3.0);
        assert_eq!(c, Vec3::new(0.5 * 0.5 + 0.125, 0.25 * 0.5 + 0.125, 1.0 * 0.5 + 0.125));
        let c = phong(n, l, n, albedo, Some(0.5), 5.0);
        assert_eq!(c, Vec3::new(0.25 + 0.5 / 32.0, 0.125 + 0.5 / 32.0, 0.5 + 0.5 / 32.0));
    }

    #[test]
    fn falloffs() {
        assert_eq!(falloff(Falloff::None, 4.0), 1.0);
        assert_eq!(falloff(Falloff::Linear, 4.0), 0.25);
        assert!((falloff(Falloff::Quadratic, 2.0) - 1.0 / (16.0 * std::f64::consts::PI)).abs() < 1e-15);
        // Not only at r = 2, where r · r = r + r (cargo-mutants' `*` → `+`
        // in the quadratic falloff passed every test): 1 / (4π · 9) at r = 3,
        // 1 / π at r = 1/2.
        assert!((falloff(Falloff::Quadratic, 3.0) - 1.0 / (36.0 * std::f64::consts::PI)).abs() < 1e-15);
        assert!((falloff(Falloff::Quadratic, 0.5) - 1.0 / std::f64::consts::PI).abs() < 1e-15);
    }
}
