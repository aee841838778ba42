//! The image a render produces: linear RGB plus the AOV layers.

/// Everything recorded for one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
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
}
