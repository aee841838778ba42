//! Render settings: the optional `render` block of a scene file, with
//! documented defaults, which command-line flags may override.

use crate::rotation::RotationConvention;
pub use crate::shading::{DEFAULT_SOFT_K, Falloff, Shadows};
use crate::stepping::Stepping;

/// Everything that decides the image besides the scene's geometry, camera,
/// lights and materials. See `docs/scene-format.md` for each field.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel *per axis*: each pixel averages spp × spp stratified samples.
    pub spp: u32,
    /// Reflection bounces after the primary hit.
    pub max_depth: u32,
    pub shadows: Shadows,
    pub falloff: Falloff,
    /// Ambient light, as a fraction of the albedo.
    pub ambient: f64,
    /// Phong specular coefficient k_s.
    pub specular: f64,
    /// Linear RGB radiance of rays that hit nothing.
    pub background: [f64; 3],
    /// Linear scale applied before the tone map.
    pub exposure: f64,
    /// A march stops with a hit when the scene distance falls below this.
    pub epsilon: f64,
    /// A march stops with a miss when t exceeds this.
    pub max_distance: f64,
    /// A march stops (counted, shaded as a miss) after this many steps.
    pub max_steps: u32,
    /// How a march steps: the step rule and the mitigations of stalls in
    /// single precision (`--stepping`; docs/precision.md).
    pub stepping: Stepping,
    pub rotation_convention: RotationConvention,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            width: 1000,
            height: 500,
            spp: 1,
            max_depth: 3,
            shadows: Shadows::Hard,
            falloff: Falloff::Linear,
            ambient: 0.05,
            specular: 0.5,
            background: [0.0, 0.0, 0.0],
            exposure: 1.0,
            epsilon: 1e-4,
            max_distance: 100.0,
            max_steps: 1000,
            stepping: Stepping::FLOOR,
            rotation_convention: RotationConvention::Course,
        }
    }
}

impl Settings {
    /// The settings as a JSON object: the keys of a scene's `render` block
    /// (which [`crate::scene::settings_over`] reads back) plus the stepping
    /// rule's fields, for `sphere info --json` and the Python API.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({
            "width": self.width,
            "height": self.height,
            "spp": self.spp,
            "max_depth": self.max_depth,
            "shadows": match self.shadows {
                Shadows::None => "none",
                Shadows::Hard => "hard",
                Shadows::Soft { .. } => "soft",
            },
            "falloff": self.falloff.name(),
            "ambient": self.ambient,
            "specular": self.specular,
            "background": self.background,
            "exposure": self.exposure,
            "epsilon": self.epsilon,
            "max_distance": self.max_distance,
            "max_steps": self.max_steps,
            "rotation_convention": self.rotation_convention.name(),
            "stepping": self.stepping.name(),
            "accumulate": self.stepping.accumulate,
            "epsilon_floor": self.stepping.epsilon_floor,
            "min_step": self.stepping.min_step,
            "relaxation": self.stepping.relaxation,
        });
        if let Shadows::Soft { k } = self.shadows {
            v["soft_k"] = k.into();
        }
        v
    }
}

/// Limits on settings, shared by the scene loader and the command line.
pub mod limits {
    /// Largest width or height.
    pub const MAX_SIDE: u32 = 32768;
    /// Largest samples per axis (64 × 64 = 4096 per pixel).
    pub const MAX_SPP: u32 = 64;
    pub const MAX_DEPTH: u32 = 64;
    pub const MAX_STEPS: u32 = 10_000_000;
    /// Bytes a whole film takes a pixel: the film's pixel, so that a new
    /// layer is counted.
    pub const BYTES_PER_PIXEL: u64 = std::mem::size_of::<crate::film::Pixel>() as u64;
}

/// Checks a resolution: each side in 1..=[`limits::MAX_SIDE`]. Returns the
/// reason on failure. Memory depends on the output (a PNG or PPM render
/// holds a few rows at any size); [`check_film`] checks a whole film.
pub fn check_resolution(width: u64, height: u64) -> Result<(), String> {
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > limits::MAX_SIDE as u64 {
            return Err(format!("{name} must be in 1..={}, got {v}", limits::MAX_SIDE));
        }
    }
    Ok(())
}

/// Checks, before it is allocated, that a whole film of `width × height`
/// (every AOV: what EXR output and the library's `render` hold) fits in
/// the memory the machine has available. Returns the reason on failure.
pub fn check_film(width: u64, height: u64) -> Result<(), String> {
    let bytes = width * height * limits::BYTES_PER_PIXEL;
    if let Some(available) = available_memory()
        && bytes > available
    {
        return Err(format!(
            "{width}x{height} needs {:.1} GiB for the whole film (every AOV, as EXR output and the library's \
             render hold it), more than the {:.1} GiB of memory available; a PNG or PPM output holds only a few rows",
            bytes as f64 / GIB,
            available as f64 / GIB
        ));
    }
    Ok(())
}

const GIB: f64 = (1u64 << 30) as f64;

/// MemAvailable from /proc/meminfo, if the system reports it.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
