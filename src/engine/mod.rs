//! Engines: interchangeable strategies that render the same [`Scene`] with
//! the same [`Settings`] into the same [`Image`].
//!
//! An engine decides how the scene distance is evaluated and how pixels are
//! scheduled; the shapes, camera and shading are shared by all of them.

mod algorithmic;
mod bands;
mod baseline;
mod simd;

use crate::error::{Error, Result};
use crate::film::{Film, Image};
use crate::scene::Scene;
use crate::settings::Settings;
use crate::stats::{Counters, Stats};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub use algorithmic::Algorithmic;
pub(crate) use bands::render_by_bands;
pub use baseline::Baseline;
pub use simd::{PlaneCulling, Simd, plane_culling};

/// The scalar engines' number types: plain floats, or in a build with the
/// `flops` feature, floats that count their operations.
#[cfg(not(feature = "flops"))]
pub(crate) type F64 = f64;
#[cfg(not(feature = "flops"))]
pub(crate) type F32 = f32;
#[cfg(feature = "flops")]
pub(crate) type F64 = crate::flops::Counted<f64>;
#[cfg(feature = "flops")]
pub(crate) type F32 = crate::flops::Counted<f32>;

/// The number type the march and shading run in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Precision {
    #[default]
    F64,
    F32,
}

impl Precision {
    pub const NAMES: [&'static str; 2] = ["f64", "f32"];

    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }

    /// The largest magnitude of a length (a position, a size, the ray's
    /// range) or an emission the renderer takes in this precision: the
    /// squares it forms of such values (|p|² in every distance, the sum of
    /// three squares of differences, up to 27 times the square of the
    /// largest) stay below the largest finite number, 1.8e308 or 3.4e38.
    /// Beyond it a distance or a falloff becomes infinite and the image is
    /// silently wrong, so a scene with more is refused
    /// ([`check_magnitudes`]).
    pub fn magnitude_limit(self) -> f64 {
        match self {
            Precision::F64 => 1e150,
            Precision::F32 => 1e18,
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "f64" => Some(Precision::F64),
            "f32" => Some(Precision::F32),
            _ => None,
        }
    }
}

/// Whether and how an engine skips objects at a march step (the `simd`
/// engine; the scalar engines always evaluate everything they need).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Culling {
    /// Every object at every step.
    Off,
    /// Skip an object only where a bound proves it farther than the nearest
    /// one: every step is the full scene's distance, so the image is that of
    /// `Off` to the last bit.
    Exact,
    /// Also skip objects a step cannot reach: steps may be longer than the
    /// distance to them (never into them), so marches take fewer steps and
    /// end a little elsewhere.
    Bounded,
}

impl Culling {
    pub const NAMES: [&'static str; 3] = ["off", "exact", "bounded"];

    /// What renders use unless told otherwise. `Bounded`, because the sweep
    /// of run time against error (`docs/precision.md`) puts `Exact` off the
    /// Pareto front: on bench96 bounded is 4× faster at the same distance
    /// from the reference. `Exact` stays for what must equal `Off` to the
    /// bit (the agreement tests of culling).
    pub const DEFAULT: Culling = Culling::Bounded;

    pub fn name(self) -> &'static str {
        match self {
            Culling::Off => "off",
            Culling::Exact => "exact",
            Culling::Bounded => "bounded",
        }
    }

    pub fn from_name(name: &str) -> Option<Culling> {
        [Culling::Off, Culling::Exact, Culling::Bounded].into_iter().find(|c| c.name() == name)
    }
}

/// What one render is asked to do.
pub struct Job<'a> {
    pub scene: &'a Scene,
    pub settings: &'a Settings,
    pub precision: Precision,
    /// How engines that can skip objects do so (see [`Culling`]).
    pub culling: Culling,
    /// Whether to leave out what contributes nothing (see
    /// [`RenderOptions::specialize`]).
    pub specialize: bool,
    /// Called with the number of rows finished so far (from any thread).
    pub progress: &'a (dyn Fn(u32) + Sync),
    /// Set (from any thread) to stop: bands not yet started are skipped.
    pub cancel: &'a AtomicBool,
    /// When the first band started (set by the band scheduler): the end of
    /// the engine's preparation.
    pub bands_started: OnceLock<Instant>,
}

pub trait Engine: Sync {
    /// The name `--engine` selects it by.
    fn name(&self) -> &'static str;
    /// One line for `--help`.
    fn summary(&self) -> &'static str;
    /// Whether it skips objects by their bounds, and so takes a
    /// [`Culling`] mode (the scalar engines evaluate what they need).
    fn culls(&self) -> bool {
        false
    }
    /// Renders on the current rayon thread pool into `film`; fails only
    /// when the film's row sink does.
    fn render(&self, job: &Job, film: &mut Film) -> Result<Counters>;
}

/// The engine renders use unless told otherwise, in the library and on the
/// command line: the fastest.
pub const DEFAULT_ENGINE: &str = "simd";

/// Every engine, in roadmap order.
pub fn engines() -> &'static [&'static dyn Engine] {
    &[&Baseline, &Algorithmic, &Simd]
}

pub fn by_name(name: &str) -> Result<&'static dyn Engine> {
    engines().iter().copied().find(|e| e.name() == name).ok_or_else(|| Error::Usage {
        message: format!(
            "unknown engine \"{name}\" (available: {})",
            engines().iter().map(|e| e.name()).collect::<Vec<_>>().join(", ")
        ),
    })
}

/// Refuses a scene with a length or emission beyond what `precision` can
/// square ([`Precision::magnitude_limit`]), naming `file` and the JSON path
/// (the scene loader takes any finite number: the limit depends on the
/// precision chosen for the render).
pub fn check_magnitudes(scene: &Scene, settings: &Settings, precision: Precision, file: &str) -> Result<()> {
    let limit = precision.magnitude_limit();
    let Some((path, value)) = scene.magnitude_over(settings, limit) else { return Ok(()) };
    let remedy = match precision {
        Precision::F32 => {
            format!(
                "render with --precision f64 (which takes up to ±{:e}) or scale the scene down",
                Precision::F64.magnitude_limit()
            )
        }
        Precision::F64 => "scale the scene down".to_string(),
    };
    Err(Error::invalid(
        file,
        &path,
        format!(
            "a magnitude of {:e} is beyond ±{limit:e}, the largest whose squares {} arithmetic holds \
             (distances and falloffs would overflow to infinity); {remedy}",
            value.abs(),
            precision.name()
        ),
    ))
}

/// How to render, besides the scene's own settings.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub engine: String,
    pub precision: Precision,
    /// Worker threads; `None` uses one per core.
    pub threads: Option<usize>,
    /// How engines that cull skip objects.
    pub culling: Culling,
    /// Whether to leave out, decided once per scene, what contributes
    /// nothing: shadow rays toward lights behind the surface, reflection
    /// rays from surfaces that do not reflect, the specular term when the
    /// specular coefficient is 0 (every engine: the one integrator does
    /// it), and in the `simd` engine the rotation of objects whose rotation
    /// is the identity. Off does all of it and renders the same image
    /// (`tests/agreement.rs`); `sphere info` lists what applies.
    pub specialize: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            engine: DEFAULT_ENGINE.to_string(),
            precision: Precision::F64,
            threads: None,
            culling: Culling::DEFAULT,
            specialize: true,
        }
    }
}

/// A finished render.
pub struct Render {
    pub image: Image,
    pub stats: Stats,
}

/// Renders `scene` with `settings` (usually `scene.settings` with
/// command-line overrides). `progress` receives the rows finished so far.
pub fn render(
    scene: &Scene,
    settings: &Settings,
    options: &RenderOptions,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Render> {
    render_cancellable(scene, settings, options, progress, &AtomicBool::new(false))
}

/// [`render`], stopped early when `cancel` is set (from another thread):
/// the bands already started finish, the others are skipped, and the
/// result is [`Error::Cancelled`]. What the Python API's Ctrl-C uses.
pub fn render_cancellable(
    scene: &Scene,
    settings: &Settings,
    options: &RenderOptions,
    progress: &(dyn Fn(u32) + Sync),
    cancel: &AtomicBool,
) -> Result<Render> {
    let mut film = Film::Whole(Image::new(0, 0));
    let stats = render_into(scene, settings, options, progress, cancel, &mut film)?;
    let Film::Whole(image) = film else { unreachable!("a whole film stays whole") };
    Ok(Render { image, stats })
}

/// Renders into `film`: a [`Film::Whole`] is replaced by the rendered
/// image (its old contents are ignored), a [`Film::Rows`] receives the
/// 8-bit rows in order. `progress` and `cancel` are as for
/// [`render_cancellable`].
pub fn render_into(
    scene: &Scene,
    settings: &Settings,
    options: &RenderOptions,
    progress: &(dyn Fn(u32) + Sync),
    cancel: &AtomicBool,
    film: &mut Film,
) -> Result<Stats> {
    let start = Instant::now();
    let engine = by_name(&options.engine)?;
    check_magnitudes(scene, settings, options.precision, "the scene")?;
    if let Film::Whole(_) = film {
        crate::settings::check_film(settings.width as u64, settings.height as u64)
            .map_err(|message| Error::Usage { message })?;
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = options.threads {
        if n == 0 {
            return Err(Error::Usage { message: "--threads must be at least 1".into() });
        }
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(|e| Error::Usage { message: format!("cannot start threads: {e}") })?;
    let job = Job {
        scene,
        settings,
        precision: options.precision,
        culling: options.culling,
        specialize: options.specialize,
        progress,
        cancel,
        bands_started: OnceLock::new(),
    };
    let counters = pool.install(|| engine.render(&job, film))?;
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let prepare_time = job.bands_started.get().map_or(Duration::ZERO, |t| t.duration_since(start));
    Ok(Stats { counters, wall_time: start.elapsed(), prepare_time, threads: pool.current_num_threads() })
}
