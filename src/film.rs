//! The image a render produces: linear RGB plus the AOV layers, and where
//! a render puts it ([`Film`]): the whole image in memory, or 8-bit rows
//! handed on as they are finished.

/// Everything recorded for one pixel: ten `f32`s in the order of
/// [`Pixel::CHANNELS`] (`repr(C)`, so that a film is one flat float array
/// for [`Image::into_channels`]).
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Pixel {
    /// Linear radiance, the mean over the pixel's samples.
    pub rgb: [f32; 3],
    /// Distance along the centre ray to its first hit; +inf on a miss.
    pub depth: f32,
    /// World-space unit normal at the centre ray's hit (facing the ray);
    /// zero on a miss.
    pub normal: [f32; 3],
    /// Index in `objects` of the object the centre ray hit; −1 on a miss.
    pub object_id: f32,
    /// March steps of every ray traced for this pixel (camera, shadow and
    /// reflection rays of all samples).
    pub steps: f32,
    /// Of those, the steps that did not move their ray (`t + d` rounded
    /// back to `t`; see `docs/precision.md`).
    pub stalls: f32,
}

impl Pixel {
    pub const MISS_ID: f32 = -1.0;
    /// The floats of a pixel, in memory order.
    pub const CHANNELS: [&'static str; 10] =
        ["r", "g", "b", "depth", "normal.x", "normal.y", "normal.z", "object_id", "steps", "stalls"];
}

impl Default for Pixel {
    fn default() -> Self {
        Pixel {
            rgb: [0.0; 3],
            depth: f32::INFINITY,
            normal: [0.0; 3],
            object_id: Pixel::MISS_ID,
            steps: 0.0,
            stalls: 0.0,
        }
    }
}

/// A rendered image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Pixel>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image { width, height, pixels: vec![Pixel::default(); width as usize * height as usize] }
    }

    pub fn pixel(&self, x: u32, y: u32) -> &Pixel {
        &self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// The film as one row-major array of `height × width ×`
    /// [`Pixel::CHANNELS`]`.len()` floats, without a copy: what the Python
    /// API hands to numpy.
    pub fn into_channels(self) -> Vec<f32> {
        bytemuck::allocation::cast_vec(self.pixels)
    }
}

/// Where a render puts its pixels: no more than its output needs.
pub enum Film<'a> {
    /// The whole image in memory with every AOV (40 bytes a pixel): what
    /// EXR output, the library's [`render`](crate::render) and the Python
    /// API need.
    Whole(Image),
    /// Only 8-bit sRGB, the rows handed on in order as they are finished:
    /// what PNG and PPM output need, in memory of a few rows whatever the
    /// image's size.
    Rows(RowSink<'a>),
}

/// The receiver of a [`Film::Rows`] render.
pub struct RowSink<'a> {
    /// The exposure of the tone map ([`crate::output::tone_map`]).
    pub exposure: f64,
    /// Takes the next rows, top to bottom: `3 × width` bytes a row, RGB.
    /// Called on one thread, never concurrently; an error stops the render
    /// and is its result.
    pub write: &'a mut (dyn FnMut(&[u8]) -> crate::Result<()> + Send),
    /// How many bytes of finished rows may wait for `write` (threads stop
    /// taking bands beyond it, but always run a few bands ahead each).
    pub window_bytes: usize,
}

impl<'a> RowSink<'a> {
    /// The bytes of rows a render holds for its writer unless told
    /// otherwise: 8 MiB, under 0.3 bytes a pixel of a 7680x4320 image,
    /// and enough that threads rarely wait behind one slow band (bands
    /// differ in cost by far more than their count: a mirror or a
    /// Mandelbulb in a few rows).
    pub const WINDOW_BYTES: usize = 8 << 20;

    pub fn new(exposure: f64, write: &'a mut (dyn FnMut(&[u8]) -> crate::Result<()> + Send)) -> Self {
        RowSink { exposure, write, window_bytes: Self::WINDOW_BYTES }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flat film has each pixel's fields in the order `CHANNELS` names,
    /// pixels row by row, and is the pixels' own allocation.
    #[test]
    fn channels_are_the_pixels_in_the_documented_order() {
        let mut image = Image::new(3, 2);
        let p = Pixel {
            rgb: [1.0, 2.0, 3.0],
            depth: 4.0,
            normal: [5.0, 6.0, 7.0],
            object_id: 8.0,
            steps: 9.0,
            stalls: 10.0,
        };
        image.pixels[4] = p; // x = 1, y = 1
        let address = image.pixels.as_ptr() as usize;
        let floats = image.into_channels();
        assert_eq!(floats.as_ptr() as usize, address, "no copy");
        assert_eq!(floats.len(), 3 * 2 * Pixel::CHANNELS.len());
        let at = 4 * Pixel::CHANNELS.len();
        assert_eq!(&floats[at..at + 10], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        let channel = |name: &str| Pixel::CHANNELS.iter().position(|c| *c == name).unwrap();
        assert_eq!(floats[at + channel("depth")], p.depth);
        assert_eq!(floats[at + channel("object_id")], p.object_id);
        assert_eq!(floats[at + channel("stalls")], p.stalls);
        assert_eq!(floats[channel("object_id")], Pixel::MISS_ID);
    }
}
