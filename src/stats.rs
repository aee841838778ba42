//! Work counters of a render, summed over threads.

use std::ops::AddAssign;
use std::time::Duration;

/// The kinds of march a packet makes, for [`Counters::occupancy`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayKind {
    /// Camera rays (and the unshaded centre rays of an even spp).
    Camera = 0,
    Shadow = 1,
    Reflection = 2,
}

impl RayKind {
    pub const ALL: [RayKind; 3] = [RayKind::Camera, RayKind::Shadow, RayKind::Reflection];

    pub fn name(self) -> &'static str {
        match self {
            RayKind::Camera => "camera",
            RayKind::Shadow => "shadow",
            RayKind::Reflection => "reflection",
        }
    }
}

/// How full the packets of one kind of march were: lanes live when a march
/// began, and lanes busy while it stepped. The two tell apart the two ways
/// lanes idle. Packets that start part empty (shadow rays only where the
/// surface faces the light, reflections only off mirrors, padding past the
/// image edge) would need rays gathered from several packets before the
/// march; lanes that finish early while their neighbours still march need
/// new rays during it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Occupancy {
    /// Packet marches, and the lanes they had (marches × lanes).
    pub marches: u64,
    pub lanes: u64,
    /// Lanes live at the start of those marches.
    pub started: u64,
    /// March steps of the live lanes, and lanes of the packet steps.
    pub steps: u64,
    pub lane_slots: u64,
}

impl AddAssign for Occupancy {
    fn add_assign(&mut self, o: Self) {
        self.marches += o.marches;
        self.lanes += o.lanes;
        self.started += o.started;
        self.steps += o.steps;
        self.lane_slots += o.lane_slots;
    }
}

/// What a render did. Counted by the engines as they go (per row, then
/// summed), so that engines can be compared by work as well as by time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Camera rays, including the extra centre ray traced for the AOVs when
    /// spp is even.
    pub primary_rays: u64,
    pub shadow_rays: u64,
    pub reflection_rays: u64,
    /// March steps of all rays.
    pub steps: u64,
    /// Steps and lane slots by kind of march (indexed by [`RayKind`]), with
    /// how full each march's packet was when it began; summed, see
    /// [`lane_slots`](Self::lane_slots).
    pub occupancy: [Occupancy; 3],
    /// Evaluations of one object's SDF (a step over k objects counts k; a
    /// normal counts 6).
    pub sdf_evals: u64,
    /// Rays (of any kind) that ran out of steps.
    pub rays_at_step_limit: u64,
    /// March steps that did not move their ray: `t + d` rounded back to `t`
    /// (d at least epsilon, so not a hit), the single-precision stall the
    /// SPHERE authors met. A ray that stalls once stalls until its step
    /// limit, as nothing else changes.
    pub stalls: u64,
    /// Pixels with at least one camera ray that ran out of steps.
    pub pixels_at_step_limit: u64,
    /// Floating-point operations, in a build with the `flops` feature
    /// (see `flops.rs`); 0 otherwise.
    pub flops: u64,
}

impl Counters {
    pub fn rays(&self) -> u64 {
        self.primary_rays + self.shadow_rays + self.reflection_rays
    }

    /// Lanes of the packet steps of every kind of march (a packet step of L
    /// lanes counts L, active or not; the scalar engines' packets have one
    /// lane, so for them this equals `steps`). `steps` over this is the
    /// lanes' occupancy: what packet divergence costs.
    pub fn lane_slots(&self) -> u64 {
        self.occupancy.iter().map(|o| o.lane_slots).sum()
    }
}

impl AddAssign for Counters {
    fn add_assign(&mut self, o: Self) {
        self.primary_rays += o.primary_rays;
        self.shadow_rays += o.shadow_rays;
        self.reflection_rays += o.reflection_rays;
        self.steps += o.steps;
        for (a, b) in self.occupancy.iter_mut().zip(o.occupancy) {
            *a += b;
        }
        self.sdf_evals += o.sdf_evals;
        self.rays_at_step_limit += o.rays_at_step_limit;
        self.stalls += o.stalls;
        self.pixels_at_step_limit += o.pixels_at_step_limit;
        self.flops += o.flops;
    }
}

/// Counters plus how long the render took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub counters: Counters,
    /// The whole render: `prepare_time`, then the bands (and, for a PNG or
    /// PPM, the encoding of their rows, which goes on beside them).
    pub wall_time: Duration,
    /// Of `wall_time`, what came before the first band: starting the
    /// threads and the engine's preparation of the scene (bounds, ball
    /// hierarchy, plane tree, walls).
    pub prepare_time: Duration,
    pub threads: usize,
}

impl Stats {
    /// A human-readable report, one `name: value` per line.
    pub fn report(&self, pixels: u64) -> String {
        let c = &self.counters;
        let rays = c.rays();
        let lane_slots = c.lane_slots();
        let per = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let secs = self.wall_time.as_secs_f64();
        format!(
            "wall time: {secs:.3} s ({threads} threads), {prep:.3} s of it preparing the scene\n\
             rays: {rays} (primary {p}, shadow {s}, reflection {r})\n\
             march steps: {steps} ({spr:.2} per ray){occupancy}{kinds}\n\
             sdf evaluations: {evals} ({epp:.1} per pixel)\n\
             rays at step limit: {rl}\n\
             pixels at step limit: {pl} of {pixels}\n\
             stalled steps (the ray did not move): {stalls}\n\
             rays per second: {rps:.3e}",
            threads = self.threads,
            prep = self.prepare_time.as_secs_f64(),
            p = c.primary_rays,
            s = c.shadow_rays,
            r = c.reflection_rays,
            steps = c.steps,
            spr = per(c.steps, rays),
            occupancy = if lane_slots == 0 {
                String::new()
            } else {
                format!(", packet lanes {:.1}% busy", 100.0 * per(c.steps, lane_slots))
            },
            kinds = if lane_slots == 0 || lane_slots == c.steps {
                String::new()
            } else {
                let kind = |k: RayKind| {
                    let o = &c.occupancy[k as usize];
                    format!(
                        "{} {:.1}% busy, {:.1}% live at the start, {:.1}% of the lane steps",
                        k.name(),
                        100.0 * per(o.steps, o.lane_slots),
                        100.0 * per(o.started, o.lanes),
                        100.0 * per(o.lane_slots, lane_slots),
                    )
                };
                format!("\npacket lanes by march: {}", RayKind::ALL.map(kind).join("; "))
            },
            evals = c.sdf_evals,
            epp = per(c.sdf_evals, pixels),
            rl = c.rays_at_step_limit,
            pl = c.pixels_at_step_limit,
            stalls = c.stalls,
            rps = if secs > 0.0 { rays as f64 / secs } else { 0.0 },
        ) + &self.flops_report(pixels)
    }

    /// The same figures as [`Stats::report`], machine-readable: for
    /// `sphere render --stats-json` and the Python API's `Render.stats`.
    /// Times in seconds; `lane_occupancy` is a fraction (null when no
    /// packet step ran); `flops` is null unless counted.
    pub fn to_json(&self, pixels: u64) -> serde_json::Value {
        let c = &self.counters;
        let lane_slots = c.lane_slots();
        serde_json::json!({
            "wall_time": self.wall_time.as_secs_f64(),
            "prepare_time": self.prepare_time.as_secs_f64(),
            "threads": self.threads,
            "pixels": pixels,
            "rays": c.rays(),
            "primary_rays": c.primary_rays,
            "shadow_rays": c.shadow_rays,
            "reflection_rays": c.reflection_rays,
            "steps": c.steps,
            "lane_slots": lane_slots,
            "lane_occupancy": if lane_slots == 0 { None } else { Some(c.steps as f64 / lane_slots as f64) },
            "occupancy": RayKind::ALL.iter().map(|&k| {
                let o = &c.occupancy[k as usize];
                (k.name().to_string(), serde_json::json!({
                    "marches": o.marches,
                    "lanes": o.lanes,
                    "started": o.started,
                    "steps": o.steps,
                    "lane_slots": o.lane_slots,
                }))
            }).collect::<serde_json::Map<_, _>>(),
            "sdf_evals": c.sdf_evals,
            "rays_at_step_limit": c.rays_at_step_limit,
            "pixels_at_step_limit": c.pixels_at_step_limit,
            "stalls": c.stalls,
            "flops": if cfg!(feature = "flops") { Some(c.flops) } else { None },
        })
    }

    /// The flop lines of a counting build (nothing in a normal build). The
    /// time of a counting build is not the engine's, so no rate is given
    /// here: `tools/flops` divides by the normal build's time.
    fn flops_report(&self, pixels: u64) -> String {
        if !cfg!(feature = "flops") {
            return String::new();
        }
        let f = self.counters.flops;
        format!("\nflops: {f} ({:.1} per pixel)", if pixels == 0 { 0.0 } else { f as f64 / pixels as f64 })
    }
}
