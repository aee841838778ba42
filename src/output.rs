//! Writing images: PNG (8-bit sRGB), EXR (linear f32 RGB plus AOV layers)
//! and PPM (binary P6, 8-bit sRGB, what peer tracers write).
//!
//! Every writer goes to a temporary file beside the target and renames it
//! into place, so a failed or interrupted write never leaves a partial image.

use crate::engine::{self, RenderOptions};
use crate::error::{Error, Result};
use crate::film::{Film, Image, Pixel, RowSink};
use crate::provenance::{PREFIX, Provenance};
use crate::scene::Scene;
use crate::settings::Settings;
use crate::stats::Stats;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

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

/// The tone map of 8-bit outputs: exposure, clamp to [0, 1], sRGB encoding,
/// rounding to the nearest of 256 levels. `linear` is the pixel's mean
/// radiance over its samples (samples are averaged before this, never after).
#[inline]
pub fn tone_map(linear: f32, exposure: f64) -> u8 {
    let v = ((linear as f64) * exposure).clamp(0.0, 1.0);
    let encoded = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (encoded * 255.0).round() as u8
}

/// [`tone_map`] for one exposure, by table: the least f32 radiance of each
/// of the 255 levels above 0, found once by bisection over the floats with
/// `tone_map` itself, so that a pixel takes a binary search instead of a
/// `pow` and gets the same level (the map only rises with the radiance).
/// The formula's `pow` was 4.6% of the samples of a 2000x1000 scene0 render
/// with its PNG (`perf record`, 1 thread), about 7% of the render's time.
///
/// The search itself was then 11% of a 2000x1000 scene0 render's samples
/// (a binary search of 8 unpredictable branches per channel), so a second
/// table indexed by a float's top 16 bits (sign, exponent and 7 bits of
/// mantissa: buckets under 1% wide) gives the level of each bucket's least
/// float, and a pixel then steps past the one or two thresholds inside its
/// bucket.
pub struct ToneMap {
    /// `least[k - 1]`: the least radiance that maps to level k or above.
    least: [f32; 255],
    /// `bucket[b]`: the level of the float with bits `b << 16`, for the
    /// non-negative finite floats (`b < 0x7f80`).
    bucket: Vec<u8>,
    exposure: f64,
}

impl ToneMap {
    pub fn new(exposure: f64) -> Self {
        // Non-negative finite floats are ordered as their bits; every
        // negative one maps to 0. Infinities and NaN go to the formula.
        let level = |bits: u32| tone_map(f32::from_bits(bits), exposure);
        let least = std::array::from_fn(|i| {
            let k = i as u8 + 1;
            let (mut lo, mut hi) = (0_u32, f32::MAX.to_bits());
            if level(hi) < k {
                return f32::INFINITY;
            }
            // level(lo) < k <= level(hi) (level(0) is 0).
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if level(mid) >= k { hi = mid } else { lo = mid }
            }
            f32::from_bits(hi)
        });
        let search = |x: f32| least.partition_point(|&t| t <= x) as u8;
        let bucket = (0..0x7f80_u32).map(|b| search(f32::from_bits(b << 16))).collect();
        ToneMap { least, bucket, exposure }
    }

    /// The 8-bit level of a pixel's mean radiance, as [`tone_map`] gives it.
    #[inline]
    pub fn level(&self, linear: f32) -> u8 {
        let bits = linear.to_bits();
        let Some(&start) = self.bucket.get((bits >> 16) as usize) else {
            // Negative (the sign bit makes the index too large), infinite
            // or NaN: the formula says.
            return tone_map(linear, self.exposure);
        };
        let mut k = start as usize;
        while k < 255 && self.least[k] <= linear {
            k += 1;
        }
        k as u8
    }

    /// `pixels` as 8-bit RGB, replacing what `out` held.
    pub fn srgb8_into(&self, pixels: &[Pixel], out: &mut Vec<u8>) {
        out.clear();
        out.resize(pixels.len() * 3, 0);
        for (rgb, p) in out.chunks_exact_mut(3).zip(pixels) {
            rgb[0] = self.level(p.rgb[0]);
            rgb[1] = self.level(p.rgb[1]);
            rgb[2] = self.level(p.rgb[2]);
        }
    }
}

/// `image` after the tone map, as 8-bit sRGB, row-major RGB.
pub fn srgb8(image: &Image, exposure: f64) -> Vec<u8> {
    let map = ToneMap::new(exposure);
    let mut out = Vec::new();
    map.srgb8_into(&image.pixels, &mut out);
    out
}

/// Refuses an output path that cannot be written, before any work is spent
/// on it: its folder must exist and take a new file (probed by creating and
/// removing one), and the path must not be a folder.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let refuse = |message: String| Error::Io { file: path.display().to_string(), message };
    if !dir.is_dir() {
        return Err(refuse(format!("the folder {} does not exist", dir.display())));
    }
    if path.is_dir() {
        return Err(refuse("is a folder, not a file name".into()));
    }
    let probe = dir.join(format!(".sphere-write-check.{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(refuse(format!("cannot write in {}: {e}", dir.display()))),
    }
}

/// Writes `image` to `path` in the format its extension names; `exposure`
/// applies to the 8-bit formats' tone map (the EXR stores radiance as is).
pub fn write_image(path: &Path, image: &Image, exposure: f64, provenance: &Provenance) -> Result<()> {
    match Format::from_path(path)? {
        Format::Exr => atomically(path, |tmp| write_exr(tmp, image, provenance)),
        format => {
            let map = ToneMap::new(exposure);
            let row = image.width as usize;
            write_8bit(path, format, image.width, image.height, provenance, |write| {
                let mut bytes = Vec::with_capacity(row * 3);
                for pixels in image.pixels.chunks(row.max(1)) {
                    map.srgb8_into(pixels, &mut bytes);
                    write(&bytes)?;
                }
                Ok(())
            })
        }
    }
}

/// Renders `scene` into the image file `path` (the format by its
/// extension) holding no more than the format needs: an EXR takes the whole
/// film with its AOVs; PNG and PPM take 8-bit rows, tone-mapped and encoded
/// as bands finish, so that memory stays a few rows deep at any size. The
/// file appears only once complete.
pub fn render_to_file(
    path: &Path,
    scene: &Scene,
    settings: &Settings,
    options: &RenderOptions,
    provenance: &Provenance,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Stats> {
    match Format::from_path(path)? {
        Format::Exr => {
            let render = engine::render(scene, settings, options, progress)?;
            write_image(path, &render.image, settings.exposure, provenance)?;
            Ok(render.stats)
        }
        format => write_8bit(path, format, settings.width, settings.height, provenance, |write| {
            let mut film = Film::Rows(RowSink::new(settings.exposure, write));
            engine::render_into(scene, settings, options, progress, &AtomicBool::new(false), &mut film)
        }),
    }
}

/// Writes `path` through a temporary file beside it, renamed into place
/// once `write` has succeeded and removed otherwise (after an error or a
/// panic: the guard's drop runs as the panic unwinds).
fn atomically<T>(path: &Path, write: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
    struct RemoveUnlessKept(PathBuf);
    impl Drop for RemoveUnlessKept {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
    let tmp = RemoveUnlessKept(temporary_path(path));
    write(&tmp.0).and_then(|v| std::fs::rename(&tmp.0, path).map(|()| v).map_err(|e| Error::io(path, &e)))
}

fn temporary_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// The writer of 8-bit rows that [`write_8bit`] hands out.
type WriteRows<'a> = dyn FnMut(&[u8]) -> Result<()> + Send + 'a;

/// Writes a PNG or PPM of `width × height` whose 8-bit RGB rows `produce`
/// hands, top to bottom, to the writer it is given: the rows go to the
/// encoder as they come; nothing of the image is held here.
fn write_8bit<T>(
    path: &Path,
    format: Format,
    width: u32,
    height: u32,
    provenance: &Provenance,
    produce: impl FnOnce(&mut WriteRows) -> Result<T>,
) -> Result<T> {
    atomically(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, &e))?;
        let out = std::io::BufWriter::with_capacity(1 << 16, file);
        let io = |e: std::io::Error| Error::io(tmp, &e);
        let encoding = |e: png::EncodingError| Error::Io { file: tmp.display().to_string(), message: e.to_string() };
        match format {
            Format::Ppm => {
                let mut out = out;
                write!(out, "P6\n{width} {height}\n255\n").map_err(io)?;
                let value = produce(&mut |rows: &[u8]| out.write_all(rows).map_err(io))?;
                out.flush().map_err(io)?;
                Ok(value)
            }
            Format::Png => {
                // The `image` crate's defaults: balanced compression, the
                // adaptive filter.
                let mut encoder = png::Encoder::new(out, width, height);
                encoder.set_color(png::ColorType::Rgb);
                encoder.set_depth(png::BitDepth::Eight);
                encoder.set_compression(png::Compression::Balanced);
                encoder.set_filter(png::Filter::Adaptive);
                for (key, value) in &provenance.attributes {
                    encoder
                        .add_text_chunk(format!("{PREFIX}{key}"), crate::provenance::ascii(value))
                        .map_err(encoding)?;
                }
                let mut stream = encoder.write_header().map_err(encoding)?.into_stream_writer().map_err(encoding)?;
                let value = produce(&mut |rows: &[u8]| stream.write_all(rows).map_err(io))?;
                stream.finish().map_err(encoding)?;
                Ok(value)
            }
            Format::Exr => unreachable!("an EXR is not 8-bit"),
        }
    })
}

/// Writes the film straight from `image`: the writer asks for each pixel as
/// it fills a block, so nothing but the blocks in flight is held besides the
/// film. (Per-channel copies of the whole image, the first version, doubled
/// the peak memory at 7680x4320: 71 bytes per pixel against 39 for PNG.)
fn write_exr(path: &Path, image: &Image, provenance: &Provenance) -> Result<()> {
    use exr::prelude::{AttributeValue, Encoding, Layer, LayerAttributes, SpecificChannels, Text, Vec2, WritableImage};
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
    let mut attributes = LayerAttributes::named("sphere");
    for (key, value) in &provenance.attributes {
        let text = |s: &str| Text::new_or_panic(crate::provenance::ascii(s));
        attributes.other.insert(text(&format!("{PREFIX}{key}")), AttributeValue::Text(text(value)));
    }
    let layer = Layer::new(size, attributes, Encoding::SMALL_LOSSLESS, channels);
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| Error::Io { file: path.display().to_string(), message: e.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_gives_the_levels_of_the_formula() {
        for exposure in [1.0, 2.0, 0.37, 10.0, 0.0, 1e-300] {
            let table = ToneMap::new(exposure);
            // Every float in [0, 4] at a stride, and each level's edges.
            let mut probes: Vec<f32> = (0..=4.0_f32.to_bits()).step_by(997).map(f32::from_bits).collect();
            for &t in table.least.iter().filter(|t| t.is_finite()) {
                probes.extend([f32::from_bits(t.to_bits() - 1), t, f32::from_bits(t.to_bits() + 1)]);
            }
            // The edges of the buckets of the first lookup (every 7th).
            for b in (1..0x7f80_u32).step_by(7) {
                probes.extend([f32::from_bits(b << 16), f32::from_bits((b << 16) - 1)]);
            }
            probes.extend([-1.0, -0.0, f32::NAN, f32::INFINITY, f32::MAX, 1e-30, f32::MIN_POSITIVE, 1e-45]);
            for x in probes {
                assert_eq!(table.level(x), tone_map(x, exposure), "radiance {x:e} at exposure {exposure}");
            }
        }
    }

    #[test]
    fn srgb_tone_map() {
        assert_eq!(tone_map(0.0, 1.0), 0);
        assert_eq!(tone_map(1.0, 1.0), 255);
        assert_eq!(tone_map(7.0, 1.0), 255);
        assert_eq!(tone_map(-1.0, 1.0), 0);
        // Linear 0.5 encodes to 0.7354 → 188.
        assert_eq!(tone_map(0.5, 1.0), 188);
        assert_eq!(tone_map(0.25, 2.0), 188);
        // The linear toe: 0.002 → 12.92·0.002·255 = 6.6 → 7.
        assert_eq!(tone_map(0.002, 1.0), 7);
    }
}
