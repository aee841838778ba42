//! Bands of rows onto threads, and their pixels into the film.
//!
//! Every engine renders an image as bands of rows (one row for the scalar
//! engines, one packet tile high for `simd`), each band a task on the
//! rayon pool. Where the pixels go is the [`Film`]'s choice:
//!
//! - [`Film::Whole`]: each band fills its own slice of one image, in
//!   whatever order the threads take them. The image is allocated zeroed
//!   (pages the kernel maps on first touch, so that the threads touch their
//!   own bands in parallel instead of one thread initialising 40 bytes a
//!   pixel before the render starts).
//! - [`Film::Rows`]: threads take bands in order from a counter, render
//!   each into a buffer of their own, tone-map it to 8-bit and pass it to a
//!   writer thread, which hands the rows to the sink in order. A thread
//!   waits before a band more than [`window`] bands ahead of the last one
//!   written, so memory stays bounded whatever the image's size.

use super::Job;
use crate::error::{Error, Result};
use crate::film::{Film, Image, Pixel, RowSink};
use crate::output::ToneMap;
use crate::settings::limits;
use crate::stats::Counters;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Condvar, Mutex, mpsc};

/// Renders bands of `band` rows (the last one may be lower) into `film`.
/// `fill(y0, pixels)` fills every pixel of the rows from `y0` on
/// (`pixels.len() / width` of them) and returns the work it did.
pub(crate) fn render_by_bands<F>(job: &Job, film: &mut Film, band: u32, fill: F) -> Result<Counters>
where
    F: Fn(u32, &mut [Pixel]) -> Counters + Sync,
{
    job.bands_started.get_or_init(std::time::Instant::now);
    let band = band.max(1);
    let fill = |y0: u32, pixels: &mut [Pixel]| {
        let mut c = fill(y0, pixels);
        // This band's operations, counted on this thread (0 unless built
        // with the `flops` feature).
        c.flops += crate::flops::take();
        c
    };
    match film {
        Film::Whole(image) => {
            let (w, h) = (job.settings.width, job.settings.height);
            // Zeroed, not `Image::new`: every pixel is written by its band.
            let pixels = bytemuck::allocation::try_zeroed_vec(w as usize * h as usize).map_err(|()| Error::Usage {
                message: format!(
                    "cannot allocate the whole film of {w}x{h} ({:.2} GiB; a PNG or PPM output holds only a few rows)",
                    (w as u64 * h as u64 * limits::BYTES_PER_PIXEL) as f64 / (1u64 << 30) as f64
                ),
            })?;
            *image = Image { width: w, height: h, pixels };
            Ok(whole(job, image, band, fill))
        }
        Film::Rows(sink) => rows(job, sink, band, fill),
    }
}

fn whole<F>(job: &Job, image: &mut Image, band: u32, fill: F) -> Counters
where
    F: Fn(u32, &mut [Pixel]) -> Counters + Sync,
{
    let w = image.width;
    let done = AtomicU32::new(0);
    // Set by a band that panics (a bug): the bands not yet started are
    // skipped, as for a cancel, instead of each meeting the bug in turn.
    let failed = AtomicBool::new(false);
    image
        .pixels
        .par_chunks_mut((w * band) as usize)
        .with_max_len(1)
        .enumerate()
        .map(|(i, pixels)| {
            if job.cancel.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
                return Counters::default();
            }
            let _flag_on_panic = SetOnPanic(&failed);
            let c = fill(i as u32 * band, pixels);
            let rows = (pixels.len() / w as usize) as u32;
            (job.progress)(done.fetch_add(rows, Ordering::Relaxed) + rows);
            c
        })
        .reduce(Counters::default, |mut a, b| {
            a += b;
            a
        })
}

/// How many bands past the last one written a thread may start: at least
/// a few per thread, and as many as `window_bytes` of 8-bit rows hold
/// ([`RowSink::window_bytes`]).
pub(crate) fn window(threads: usize, band_bytes: usize, window_bytes: usize) -> u32 {
    let few = 4 * threads as u32 + 4;
    few.max((window_bytes / band_bytes.max(1)).min(u32::MAX as usize) as u32)
}

/// What the threads of a [`Film::Rows`] render share.
struct Order {
    /// Bands handed to the sink so far (the next one to write is this).
    written: Mutex<u32>,
    progressed: Condvar,
    /// The writer failed or the render was cancelled: take no more bands.
    stop: AtomicBool,
    /// 8-bit buffers the writer has finished with, for reuse.
    free: Mutex<Vec<Vec<u8>>>,
}

impl Order {
    /// Stops the render and wakes every waiting thread. `stop` is set under
    /// the lock the waiters check it under: set outside it, a thread that
    /// had just found it false could miss the wake-up and wait forever.
    fn halt(&self) {
        let written = self.written.lock().expect("not poisoned");
        self.stop.store(true, Ordering::Relaxed);
        drop(written);
        self.progressed.notify_all();
    }
}

/// Sets its flag when dropped by a panicking thread.
struct SetOnPanic<'a>(&'a AtomicBool);

impl Drop for SetOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}

/// Halts the render when dropped by a panicking thread.
struct HaltOnPanic<'a>(&'a Order);

impl Drop for HaltOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.halt();
        }
    }
}

fn rows<F>(job: &Job, sink: &mut RowSink, band: u32, fill: F) -> Result<Counters>
where
    F: Fn(u32, &mut [Pixel]) -> Counters + Sync,
{
    let (w, h) = (job.settings.width as usize, job.settings.height);
    let bands = h.div_ceil(band);
    let window = window(rayon::current_num_threads(), w * band as usize * 3, sink.window_bytes);
    let map = ToneMap::new(sink.exposure);
    let next = AtomicU32::new(0);
    let order = Order {
        written: Mutex::new(0),
        progressed: Condvar::new(),
        stop: AtomicBool::new(false),
        free: Mutex::new(Vec::new()),
    };
    let write = &mut *sink.write;
    let (sent, received) = mpsc::channel::<(u32, Vec<u8>)>();
    std::thread::scope(|scope| {
        // Owned here, so that a panic in a band drops it as it unwinds: the
        // writer's loop then ends and the scope's join of it returns.
        let sent = sent;
        let order = &order;
        // The writer: bands arrive in any order and leave in order.
        let writer = scope.spawn(move || -> Result<()> {
            let mut pending = BTreeMap::new();
            let mut at = 0;
            for (i, bytes) in received {
                pending.insert(i, bytes);
                while let Some(bytes) = pending.remove(&at) {
                    if let Err(e) = write(&bytes) {
                        order.halt();
                        return Err(e);
                    }
                    order.free.lock().expect("not poisoned").push(bytes);
                    at += 1;
                    *order.written.lock().expect("not poisoned") = at;
                    order.progressed.notify_all();
                }
            }
            Ok(())
        });
        let done = AtomicU32::new(0);
        let counters: Vec<Counters> = rayon::broadcast(|_| {
            // A band that panics (a bug) halts the others, which would
            // otherwise wait for its rows forever; the panic then goes on.
            let _halt_on_panic = HaltOnPanic(order);
            let mut counters = Counters::default();
            let mut pixels = vec![Pixel::default(); w * band as usize];
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= bands {
                    break;
                }
                let mut written = order.written.lock().expect("not poisoned");
                while i >= *written + window && !order.stop.load(Ordering::Relaxed) {
                    written = order.progressed.wait(written).expect("not poisoned");
                }
                drop(written);
                if order.stop.load(Ordering::Relaxed) || job.cancel.load(Ordering::Relaxed) {
                    order.halt();
                    break;
                }
                let y0 = i * band;
                let rows = band.min(h - y0);
                let pixels = &mut pixels[..w * rows as usize];
                counters += fill(y0, pixels);
                let mut bytes = order.free.lock().expect("not poisoned").pop().unwrap_or_default();
                map.srgb8_into(pixels, &mut bytes);
                if sent.send((i, bytes)).is_err() {
                    break; // the writer failed; its error is the result
                }
                (job.progress)(done.fetch_add(rows, Ordering::Relaxed) + rows);
            }
            counters
        });
        drop(sent);
        // A panic in the writer is a bug: it goes on as one.
        writer.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
        Ok(counters.into_iter().fold(Counters::default(), |mut a, b| {
            a += b;
            a
        }))
    })
}
