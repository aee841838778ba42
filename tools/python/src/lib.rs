//! `sphere._native`: the Rust side of the Python API (`import sphere`).
//!
//! A thin layer over the `sphere` library, as the CLI is: it converts
//! arguments, releases the GIL while the renderer works, and hands the film
//! to numpy without a copy. The Python package (`python/sphere/`) wraps
//! it in the documented API: keyword arguments, dicts, array views.
//! Settings travel as JSON text in both directions, so that every check
//! and every message is the library's own (`sphere::scene::settings_over`).

use numpy::{
    IntoPyArray, PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use sphere::engine::{self, Culling, Precision, RenderOptions};
use sphere::film::{Image, Pixel};
use sphere::provenance::{self, Provenance};
use sphere::rotation::RotationConvention;
use sphere::stepping::Stepping;
use sphere::{Error, output, probe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

pyo3::create_exception!(
    sphere,
    SceneError,
    PyValueError,
    "A scene (or a setting) is malformed: the message names the file and the JSON path."
);

/// The Python exception for a library error: bad input raises
/// `SceneError` (a `ValueError`), a failed read or write `OSError`.
fn to_py(e: Error) -> PyErr {
    match e {
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        Error::Usage { .. } => PyValueError::new_err(e.to_string()),
        Error::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
        Error::Json { .. } | Error::Invalid { .. } => SceneError::new_err(e.to_string()),
    }
}

/// A loaded, validated scene.
#[pyclass(frozen, module = "sphere._native")]
struct Scene {
    scene: sphere::Scene,
    source: String,
    /// The SHA-256 of the scene's text, for the images' headers.
    sha256: String,
}

#[pymethods]
impl Scene {
    /// Reads a scene file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Scene> {
        let source = path.display().to_string();
        let text = sphere::Scene::read_text(&path).map_err(to_py)?;
        let scene = sphere::Scene::from_json(&text, &source).map_err(to_py)?;
        Ok(Scene { scene, source, sha256: provenance::sha256_hex(text.as_bytes()) })
    }

    /// Parses scene JSON; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_json(text: &str, source: &str) -> PyResult<Scene> {
        let scene = sphere::Scene::from_json(text, source).map_err(to_py)?;
        Ok(Scene { scene, source: source.to_string(), sha256: provenance::sha256_hex(text.as_bytes()) })
    }

    /// What `sphere info --json` prints, as JSON text.
    fn info_json(&self) -> String {
        sphere::info::summary(&self.scene).to_string()
    }

    /// The scene's own render settings, as JSON text.
    fn settings_json(&self) -> String {
        self.scene.settings.to_json().to_string()
    }

    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    fn __len__(&self) -> usize {
        self.scene.objects.len()
    }
}

/// How to render beyond the scene's settings, as the Python package sends
/// it (JSON): the engine options, the stepping rule, and `settings`, a
/// render block applied over the scene's own.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    engine: String,
    precision: String,
    threads: Option<usize>,
    culling: Option<String>,
    specialize: bool,
    stepping: Option<String>,
    relaxation: Option<f64>,
    epsilon_floor: Option<bool>,
    settings: serde_json::Value,
}

impl Request {
    /// The library's options and settings, every argument checked; errors
    /// name the argument.
    fn options(&self, scene: &Scene) -> PyResult<(RenderOptions, sphere::Settings)> {
        let bad = |arg: &str, got: &str, names: &[&str]| {
            PyValueError::new_err(format!("{arg}: unknown {arg} '{got}' (expected one of: {})", names.join(", ")))
        };
        let names: Vec<&str> = engine::engines().iter().map(|e| e.name()).collect();
        engine::by_name(&self.engine).map_err(|_| bad("engine", &self.engine, &names))?;
        let precision = Precision::from_name(&self.precision)
            .ok_or_else(|| bad("precision", &self.precision, &Precision::NAMES))?;
        let culling = match &self.culling {
            None => Culling::DEFAULT,
            Some(c) => Culling::from_name(c).ok_or_else(|| bad("culling", c, &Culling::NAMES))?,
        };
        if self.threads == Some(0) {
            return Err(PyValueError::new_err("threads: must be at least 1, got 0"));
        }
        let mut settings =
            sphere::scene::settings_over(&scene.scene.settings, &self.settings, "render()").map_err(to_py)?;
        if let Some(name) = &self.stepping {
            let presets: Vec<&str> = Stepping::PRESETS.iter().map(|(n, _)| *n).collect();
            settings.stepping = Stepping::from_name(name).ok_or_else(|| bad("stepping", name, &presets))?;
        }
        if let Some(w) = self.relaxation {
            settings.stepping.relaxation = w;
        }
        if let Some(floor) = self.epsilon_floor {
            settings.stepping.epsilon_floor = floor;
        }
        settings.stepping.check().map_err(|e| PyValueError::new_err(format!("stepping/relaxation: {e}")))?;
        let options = RenderOptions {
            engine: self.engine.clone(),
            precision,
            threads: self.threads,
            culling,
            specialize: self.specialize,
        };
        Ok((options, settings))
    }
}

/// Renders `scene` as `request` (JSON, see [`Request`]) asks; returns the
/// film (height × width × 10 float32, the channels of `Pixel`), the
/// statistics and the settings used (JSON text).
///
/// The render runs on its own thread while this one waits without the
/// GIL, waking every 50 ms to let Python handle signals: Ctrl-C stops the
/// render between bands and raises `KeyboardInterrupt`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    request: &str,
) -> PyResult<(Bound<'py, PyArray3<f32>>, String, String, Vec<(String, String)>)> {
    let request: Request = serde_json::from_str(request)
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: a malformed render request: {e}")))?;
    let (options, settings) = request.options(scene)?;
    let cancel = AtomicBool::new(false);
    let mut interrupt = None;
    let result = std::thread::scope(|s| {
        let (done, wait) = mpsc::channel();
        let (scene, settings, options, cancel) = (&scene.scene, &settings, &options, &cancel);
        s.spawn(move || {
            let r = engine::render_cancellable(scene, settings, options, &|_| {}, cancel);
            let _ = done.send(r);
        });
        let mut wait = Some(wait);
        loop {
            let rx = wait.take().expect("the receiver is put back");
            let (got, rx) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
            wait = Some(rx);
            match got {
                Ok(r) => return r,
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(Error::Usage { message: "internal error: the render thread stopped".into() });
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupt.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        interrupt = Some(e);
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
        }
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let render = result.map_err(to_py)?;
    let (w, h) = (settings.width as usize, settings.height as usize);
    let stats = render.stats.to_json((w * h) as u64).to_string();
    let film = render.image.into_channels().into_pyarray(py).reshape([h, w, Pixel::CHANNELS.len()])?;
    let mut made = Provenance::of_render(&settings, &options, &scene.source, None);
    made.attributes.insert(3, ("scene_sha256".to_string(), scene.sha256.clone()));
    Ok((film, stats, settings.to_json().to_string(), made.attributes))
}

/// The signed distance of object `index` of `scene` at each row of
/// `points` (N × 3 float64), in the scene's rotation convention unless
/// one is given.
#[pyfunction]
#[pyo3(signature = (scene, index, points, rotation_convention = None))]
fn sdf<'py>(
    py: Python<'py>,
    scene: &Scene,
    index: usize,
    points: PyReadonlyArray2<'py, f64>,
    rotation_convention: Option<&str>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if points.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!("points: expected shape (N, 3), got {:?}", points.shape())));
    }
    let convention = match rotation_convention {
        None => scene.scene.settings.rotation_convention,
        Some(name) => RotationConvention::from_name(name).ok_or_else(|| {
            PyValueError::new_err(format!(
                "rotation_convention: unknown '{name}' (expected one of: {})",
                RotationConvention::NAMES.join(", ")
            ))
        })?,
    };
    let object = probe::object(&scene.scene, index, convention).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let p: Vec<[f64; 3]> = points.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let d = py.detach(|| probe::distances(&object, &p));
    Ok(d.into_pyarray(py))
}

/// The film's channels as pixels (a copy: the encoders take an `Image`).
fn image(film: &PyReadonlyArray3<'_, f32>) -> PyResult<Image> {
    let shape = film.shape();
    if shape[2] != Pixel::CHANNELS.len() {
        return Err(PyValueError::new_err(format!("film: expected shape (H, W, 10), got {shape:?}")));
    }
    let floats = film.as_slice().map_err(|_| PyValueError::new_err("film: must be C-contiguous"))?;
    let pixels: Vec<Pixel> = bytemuck::cast_slice::<f32, Pixel>(floats).to_vec();
    Ok(Image { width: shape[1] as u32, height: shape[0] as u32, pixels })
}

/// The documented tone map (`docs/shading.md`): H × W × 3 uint8 sRGB.
#[pyfunction]
fn to_srgb8<'py>(
    py: Python<'py>,
    film: PyReadonlyArray3<'py, f32>,
    exposure: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(PyValueError::new_err(format!("exposure: must be > 0, got {exposure}")));
    }
    let image = image(&film)?;
    let (h, w) = (image.height as usize, image.width as usize);
    output::srgb8(&image, exposure).into_pyarray(py).reshape([h, w, 3])
}

/// Writes the film as the CLI does (format by extension: .png, .exr, .ppm;
/// atomically), with `made` (how the render was made) in its header.
#[pyfunction]
fn save(film: PyReadonlyArray3<'_, f32>, path: PathBuf, exposure: f64, made: Vec<(String, String)>) -> PyResult<()> {
    output::Format::from_path(&path).map_err(to_py)?;
    let image = image(&film)?;
    output::write_image(&path, &image, exposure, &Provenance { attributes: made }).map_err(to_py)
}

/// The engines as JSON text (the default first).
#[pyfunction]
fn engines_json() -> String {
    sphere::info::engines().to_string()
}

/// The instruction set the simd engine uses on this machine.
#[pyfunction]
fn isa() -> &'static str {
    sphere::simd::Isa::choose().name()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(sdf, m)?)?;
    m.add_function(wrap_pyfunction!(to_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(save, m)?)?;
    m.add_function(wrap_pyfunction!(engines_json, m)?)?;
    m.add_function(wrap_pyfunction!(isa, m)?)?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("__version__", concat!(env!("CARGO_PKG_VERSION"), "+", env!("SPHERE_REVISION")))?;
    m.add("CHANNELS", Pixel::CHANNELS.to_vec())?;
    Ok(())
}
