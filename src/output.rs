//! Writing images: PNG (8-bit sRGB), EXR (linear f32 RGB plus AOV layers)
//! and PPM (binary P6, 8-bit sRGB, what peer tracers write).
//!
//! Every writer goes to a temporary file beside the target and renames it
//! into place, so a failed or interrupted write never leaves a partial image.

use crate::error::{Error, Result};
use crate::film::Image;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Exr,
    Ppm,
}

impl Format {
    /// The format a file name asks for, by its extension.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(Format::Png),
            Some("exr") => Ok(Format::Exr),
            Some("ppm") => Ok(Format::Ppm),
            _ => Err(Error::Usage {
                message: format!("{}: unknown output format (use a .png, .exr or .ppm file name)", path.display()),
            }),
        }
    }
}

/// EXR channel names of the AOV layers (besides R, G, B).
pub const EXR_AOV_CHANNELS: [&str; 7] = ["depth", "normal.X", "normal.Y", "normal.Z", "object_id", "steps", "stalls"];

/// Writes `image` to `path` in the format its extension names; `exposure`
/// applies to the 8-bit formats' tone map (the EXR stores radiance as is).
pub fn write_image(path: &Path, image: &Image, exposure: f64) -> Result<()> {
    let format = Format::from_path(path)?;
    let tmp = temporary_path(path);
    let written = match format {
        Format::Png => write_png(&tmp, image, exposure),
        Format::Ppm => write_ppm(&tmp, image, exposure),
        Format::Exr => write_exr(&tmp, image),
    };
    let result = written.and_then(|()| std::fs::rename(&tmp, path).map_err(|e| Error::io(path, &e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn temporary_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn write_png(path: &Path, image: &Image, exposure: f64) -> Result<()> {
    let bytes = image.to_srgb8(exposure);
    image::save_buffer_with_format(
        path,
        &bytes,
        image.width,
        image.height,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::Io { file: path.display().to_string(), message: e.to_string() })
}

fn write_ppm(path: &Path, image: &Image, exposure: f64) -> Result<()> {
    let mut out = Vec::with_capacity(image.pixels.len() * 3 + 32);
    write!(out, "P6\n{} {}\n255\n", image.width, image.height).expect("writing to a Vec cannot fail");
    out.extend_from_slice(&image.to_srgb8(exposure));
    std::fs::write(path, out).map_err(|e| Error::io(path, &e))
}

/// Writes the film straight from `image`: the writer asks for each pixel as
/// it fills a block, so nothing but the blocks in flight is held besides the
/// film. (Per-channel copies of the whole image, the first version, doubled
/// the peak memory at 7680x4320: 71 bytes per pixel against 39 for PNG.)
fn write_exr(path: &Path, image: &Image) -> Result<()> {
    use exr::prelude::{Encoding, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage};
    let width = image.width as usize;
    let [depth, nx, ny, nz, id, steps, stalls] = EXR_AOV_CHANNELS;
    let channels = SpecificChannels::build()
        .with_channel("R")
        .with_channel("G")
        .with_channel("B")
        .with_channel(depth)
        .with_channel(nx)
        .with_channel(ny)
        .with_channel(nz)
        .with_channel(id)
        .with_channel(steps)
        .with_channel(stalls)
        .with_pixel_fn(|pos: Vec2<usize>| {
            let p = &image.pixels[pos.y() * width + pos.x()];
            let [r, g, b] = p.rgb;
            let [x, y, z] = p.normal;
            (r, g, b, p.depth, x, y, z, p.object_id, p.steps, p.stalls)
        });
    let size = (width, image.height as usize);
    let layer = Layer::new(size, LayerAttributes::named("sphere"), Encoding::SMALL_LOSSLESS, channels);
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| Error::Io { file: path.display().to_string(), message: e.to_string() })
}
