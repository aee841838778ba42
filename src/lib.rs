//! sphere: a fast, accurate sphere tracer for signed-distance scenes.
//!
//! The library is what the `sphere` command line, the tests and the tools
//! use. A render in five lines:
//!
//! ```no_run
//! let scene = sphere::Scene::load("scenes/showcase.json".as_ref()).unwrap();
//! let options = sphere::RenderOptions::default();
//! let render = sphere::render(&scene, &scene.settings, &options, &|_| {}).unwrap();
//! let made = sphere::provenance::Provenance::of_render(&scene.settings, &options, "showcase", None);
//! sphere::output::write_image("out.png".as_ref(), &render.image, scene.settings.exposure, &made).unwrap();
//! ```

#![deny(unsafe_code)]

pub mod bench;
pub mod bvh;
pub mod camera;
pub mod engine;
pub mod error;
pub mod film;
pub mod flops;
pub mod info;
pub mod instance;
pub mod integrator;
pub mod output;
pub mod planes;
pub mod probe;
pub mod provenance;
pub mod real;
pub mod rng;
pub mod rotation;
pub mod scene;
pub mod sdf;
pub mod settings;
pub mod shading;
pub mod simd;
pub mod stats;
pub mod stepping;
pub mod vector;

pub use engine::{Precision, Render, RenderOptions, render};
pub use error::{Error, Result};
pub use film::{Image, Pixel};
pub use scene::Scene;
pub use settings::Settings;
pub use stats::Stats;
