//! One walkthrough frame in any mode: `brute` and `frustum` straight from the raster core,
//! `overlay` from the PVS lookup (docs/METHOD.md §5) — falling back to `frustum`, and saying so,
//! where the database has nothing for the eye — and `ideal`, exactly what the tracer sees (the
//! lower bound of any culling method; its tracing is not part of its frame's cost).

use std::time::Instant;

use serde::Serialize;

use super::visible::{Fallback, Lookup, PvsRuntime, PvsStats};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::gpu::{RasterMode, RasterStats, Renderer, VisibleSet};
use crate::ids::{MirrorId, PolygonId};
use crate::tracer::{trace_frame, Frame};
use crate::world::World;

pub use crate::gpu::FrameMode;

/// A frame's statistics: the paper's Table 1 columns, what was submitted, and the timings.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameStats {
    /// The mode asked for (an overlay frame that fell back says so in `fallback`).
    pub mode: FrameMode,
    /// Polygons drawn in the direct view / through mirrors / in all (Table 1).
    pub polygons_direct: u64,
    pub polygons_reflected: u64,
    pub polygons_drawn: u64,
    pub triangles_submitted: u64,
    /// PVS lookup on the CPU (overlay only).
    pub cpu_cull_seconds: f64,
    /// All CPU work from the camera to the recorded commands: the lookup, per-cluster culling,
    /// draw lists and encoding (the GPU's work is `gpu_seconds`).
    pub cpu_seconds: f64,
    /// Bytes uploaded for the frame (indirect arguments, uniform blocks).
    pub upload_bytes: u64,
    /// Draw submission to GPU completion (no readback).
    pub gpu_wall_seconds: f64,
    pub gpu_seconds: Option<f64>,
    /// CPU culling + GPU wall: what a frame costs end to end without the readback.
    pub frame_seconds: f64,
    /// Why an overlay frame was drawn in frustum mode instead, if it was.
    pub fallback: Option<Fallback>,
    pub pvs: Option<PvsStats>,
    pub raster: RasterStats,
}

impl FrameStats {
    /// A frame's figures from what the raster core submitted and, for overlay frames, the
    /// lookup's statistics; `frame_seconds` is the whole frame's wall time.
    fn of_raster(
        mode: FrameMode,
        raster: RasterStats,
        pvs: Option<PvsStats>,
        fallback: Option<Fallback>,
        frame_seconds: f64,
    ) -> FrameStats {
        // What was submitted, in every mode (for overlay: the sets' polygons that have triangles).
        let (polygons_direct, polygons_reflected) = (raster.polygons_direct, raster.polygons_reflected);
        FrameStats {
            mode,
            polygons_direct,
            polygons_reflected,
            polygons_drawn: polygons_direct + polygons_reflected,
            triangles_submitted: raster.triangles_direct + raster.triangles_reflected,
            cpu_cull_seconds: pvs.as_ref().map_or(0.0, |p| p.cull_seconds),
            cpu_seconds: pvs.as_ref().map_or(0.0, |p| p.cull_seconds) + raster.cpu_seconds,
            upload_bytes: raster.upload_bytes,
            gpu_wall_seconds: raster.wall_seconds,
            gpu_seconds: raster.gpu_seconds,
            frame_seconds,
            fallback,
            pvs,
            raster,
        }
    }

    /// The run of median frame time among `runs` (at least one): the upper median of an even
    /// count.
    fn median_by_frame_time(mut runs: Vec<FrameStats>) -> FrameStats {
        runs.sort_by(|a, b| a.frame_seconds.total_cmp(&b.frame_seconds));
        runs.swap_remove(runs.len() / 2)
    }
}

/// The timed frames per mode [`WalkRenderer::timed_draws`] aims at (at rest, in a round of
/// every mode, these many seconds at least), and the most rounds it draws.
pub const MIN_TIMED_SECONDS: f64 = 0.5;
pub const MAX_ROUNDS: u32 = 31;

/// Rounds of `round_seconds` each: `repeats` at least, enough for [`MIN_TIMED_SECONDS`], at
/// most [`MAX_ROUNDS`] (and `repeats` where that is more).
fn rounds_for(repeats: u32, round_seconds: f64) -> u32 {
    let wanted = (MIN_TIMED_SECONDS / round_seconds.max(1e-6)).ceil().min(MAX_ROUNDS as f64) as u32;
    repeats.max(1).max(wanted)
}

/// The polygons the tracer's `frame` shows: layer 0's ids as the direct set, and per mirror the
/// layer-1 ids of the pixels whose layer 0 shows that mirror (every mirror seen gets a set, so
/// it gets its reflection pass).
pub fn ideal_set(world: &World, frame: &Frame) -> VisibleSet {
    let scene = &world.scene;
    let mut direct = std::collections::BTreeSet::new();
    let mut reflected = vec![None::<std::collections::BTreeSet<u32>>; scene.mirrors.len()];
    for (i, &id) in frame.ids[0].iter().enumerate() {
        if id == 0 {
            continue;
        }
        direct.insert(id);
        if let Some(m) = scene.mirror_of(PolygonId(id)) {
            let set = reflected[m].get_or_insert_with(Default::default);
            if let Some(&seen) = frame.ids.get(1).map(|layer| &layer[i]) {
                if seen != 0 {
                    set.insert(seen);
                }
            }
        }
    }
    VisibleSet::of_polygons(
        direct.into_iter().map(PolygonId).collect(),
        reflected
            .into_iter()
            .enumerate()
            .filter_map(|(m, s)| Some((MirrorId::from_index(m), s?.into_iter().map(PolygonId).collect())))
            .collect(),
    )
}

/// The raster core plus, for overlay frames, a loaded PVS database.
pub struct WalkRenderer<'w> {
    pub world: &'w World,
    pub renderer: Renderer,
    pub pvs: Option<PvsRuntime>,
    /// The last ideal frame's camera and set (tracing it again for every repeat of a timed draw
    /// would only cost time).
    ideal: Option<(Camera, VisibleSet)>,
}

impl<'w> WalkRenderer<'w> {
    pub fn new(world: &'w World, renderer: Renderer, pvs: Option<PvsRuntime>) -> Self {
        WalkRenderer { world, renderer, pvs, ideal: None }
    }

    /// Traces the ideal set of `camera`, once per camera: the set covers layers 0 and 1 (deeper
    /// levels are frustum-culled), so one bounce is traced whatever the frame's depth.
    fn trace_ideal(&mut self, camera: &Camera) {
        if !self.ideal.as_ref().is_some_and(|(c, _)| c == camera) {
            let (frame, _) = trace_frame(self.world, camera, 1);
            self.ideal = Some((*camera, ideal_set(self.world, &frame)));
        }
    }

    /// Takes the ideal set of `camera` from a tracer frame of it the caller already has (at
    /// least one bounce), so an `ideal` draw does not trace it again.
    pub fn use_traced(&mut self, camera: &Camera, traced: &Frame) {
        self.ideal = Some((*camera, ideal_set(self.world, traced)));
    }

    /// Draws one frame (no readback).
    pub fn draw(&mut self, camera: &Camera, depth: u32, mode: FrameMode) -> Result<FrameStats> {
        if mode == FrameMode::Ideal {
            // Traced before the clock starts: the ideal frame's cost is drawing its set.
            camera.validate().map_err(Error::Camera)?;
            crate::gpu::frame::check_depth(depth)?;
            self.trace_ideal(camera);
        }
        let start = Instant::now();
        let (raster, pvs, fallback) = match mode {
            FrameMode::Brute => (self.renderer.draw(camera, depth, RasterMode::Brute)?, None, None),
            FrameMode::Frustum => (self.renderer.draw(camera, depth, RasterMode::Frustum)?, None, None),
            FrameMode::Occlusion => (self.renderer.draw(camera, depth, RasterMode::Occlusion)?, None, None),
            FrameMode::Overlay | FrameMode::OverlayOcclusion => {
                let runtime = self
                    .pvs
                    .as_ref()
                    .ok_or(Error::Param { field: "pvs", message: "overlay frames need a PVS database".into() })?;
                // (A non-finite eye is outside every cell: the frustum draw rejects the camera.)
                match runtime.lookup(&self.world.scene, camera) {
                    Lookup::Sets(sets, stats) => {
                        let raster = if mode == FrameMode::OverlayOcclusion {
                            self.renderer.draw_visible_occluded(camera, depth, &sets)?
                        } else {
                            self.renderer.draw_visible(camera, depth, &sets)?
                        };
                        (raster, Some(stats), None)
                    }
                    Lookup::Fallback(why) => {
                        // Without sets, the mode's culling of the whole scene.
                        let fallback = if mode == FrameMode::OverlayOcclusion {
                            RasterMode::Occlusion
                        } else {
                            RasterMode::Frustum
                        };
                        (self.renderer.draw(camera, depth, fallback)?, None, Some(why))
                    }
                }
            }
            FrameMode::Ideal => {
                let (_, sets) = self
                    .ideal
                    .as_ref()
                    .ok_or(Error::Param { field: "mode", message: "the ideal frame's set was not traced".into() })?;
                (self.renderer.draw_visible(camera, depth, sets)?, None, None)
            }
        };
        Ok(FrameStats::of_raster(mode, raster, pvs, fallback, start.elapsed().as_secs_f64()))
    }

    /// Times one frame: a warm-up draw (pipeline compilation is not a frame's cost), then the
    /// median by frame time of `repeats` draws.
    pub fn timed_draw(&mut self, camera: &Camera, depth: u32, mode: FrameMode, repeats: u32) -> Result<FrameStats> {
        self.draw(camera, depth, mode)?;
        let runs = (0..repeats.max(1)).map(|_| self.draw(camera, depth, mode)).collect::<Result<Vec<_>>>()?;
        Ok(FrameStats::median_by_frame_time(runs))
    }

    /// Times `modes` at one camera in interleaved rounds, so that a slow spell of the machine
    /// falls on every mode alike: a warm-up frame of each, then rounds of one frame per mode, at
    /// least `repeats` and as many as make [`MIN_TIMED_SECONDS`] (at most [`MAX_ROUNDS`]: short
    /// frames are the noisiest); each mode's median by frame time, and the rounds. An occlusion
    /// mode draws two untimed frames before its timed one, so its history is the frame before at
    /// the same camera, steady (the modes share one history).
    pub fn timed_draws(
        &mut self,
        camera: &Camera,
        depth: u32,
        modes: &[FrameMode],
        repeats: u32,
    ) -> Result<(Vec<FrameStats>, u32)> {
        let warm: Vec<FrameStats> = modes.iter().map(|&m| self.draw(camera, depth, m)).collect::<Result<_>>()?;
        let round_seconds: f64 = warm.iter().map(|s| s.frame_seconds).sum();
        let rounds = rounds_for(repeats, round_seconds);
        let mut runs: Vec<Vec<FrameStats>> = vec![Vec::new(); modes.len()];
        for _ in 0..rounds {
            for (k, &mode) in modes.iter().enumerate() {
                if mode.occludes() {
                    self.draw(camera, depth, mode)?;
                    self.draw(camera, depth, mode)?;
                }
                runs[k].push(self.draw(camera, depth, mode)?);
            }
        }
        Ok((runs.into_iter().map(FrameStats::median_by_frame_time).collect(), rounds))
    }

    /// Draws one frame and reads it back.
    pub fn render(&mut self, camera: &Camera, depth: u32, mode: FrameMode) -> Result<(Frame, FrameStats)> {
        let mut stats = self.draw(camera, depth, mode)?;
        let rb = Instant::now();
        let frame = self.renderer.read_back(depth)?;
        stats.raster.readback_seconds = rb.elapsed().as_secs_f64();
        Ok((frame, stats))
    }
}

#[cfg(test)]
mod tests {
    //! Table 1's and stats.json's per-frame figures from known raster counts (the GPU tests
    //! check them against real frames; these need no adapter).

    use super::*;

    fn raster(direct: u64, reflected: u64, triangles: (u64, u64)) -> RasterStats {
        RasterStats {
            polygons_direct: direct,
            polygons_reflected: reflected,
            triangles_direct: triangles.0,
            triangles_reflected: triangles.1,
            wall_seconds: 0.25,
            gpu_seconds: Some(0.125),
            ..Default::default()
        }
    }

    #[test]
    fn frame_figures_add_the_direct_and_reflected_submissions() {
        let pvs = PvsStats { cull_seconds: 0.5, polygons_direct: 9, ..Default::default() };
        let s = FrameStats::of_raster(FrameMode::Overlay, raster(7, 5, (20, 9)), Some(pvs), None, 0.75);
        assert_eq!((s.polygons_direct, s.polygons_reflected, s.polygons_drawn), (7, 5, 12));
        assert_eq!(s.triangles_submitted, 29);
        assert_eq!(
            (s.cpu_cull_seconds, s.gpu_wall_seconds, s.gpu_seconds, s.frame_seconds),
            (0.5, 0.25, Some(0.125), 0.75)
        );
        assert_eq!(s.pvs.map(|p| p.polygons_direct), Some(9));
        let brute = FrameStats::of_raster(FrameMode::Brute, raster(3, 0, (4, 0)), None, None, 0.5);
        assert_eq!((brute.polygons_drawn, brute.triangles_submitted, brute.cpu_cull_seconds), (3, 4, 0.0));
    }

    #[test]
    fn short_frames_get_more_rounds_up_to_a_cap() {
        // A 0.6 s round needs no more than asked; a 0.1 s one five; a 10 ms one the cap.
        assert_eq!(rounds_for(5, 0.6), 5);
        assert_eq!(rounds_for(3, 0.1), 5);
        assert_eq!(rounds_for(5, 0.01), MAX_ROUNDS);
        assert_eq!(rounds_for(40, 0.01), 40, "never fewer than asked");
        assert_eq!(rounds_for(0, 1.0), 1);
    }

    #[test]
    fn the_timed_frame_is_the_median_by_frame_time() {
        let runs = |times: &[f64]| {
            times
                .iter()
                .enumerate()
                .map(|(k, &t)| FrameStats { frame_seconds: t, polygons_drawn: k as u64, ..Default::default() })
                .collect::<Vec<_>>()
        };
        // Sorted 0.1, 0.2, 0.3, 0.4: the upper median is 0.3, the third run.
        let m = FrameStats::median_by_frame_time(runs(&[0.4, 0.1, 0.3, 0.2]));
        assert_eq!((m.frame_seconds, m.polygons_drawn), (0.3, 2));
        let m = FrameStats::median_by_frame_time(runs(&[0.9, 0.2, 0.5]));
        assert_eq!((m.frame_seconds, m.polygons_drawn), (0.5, 2));
        assert_eq!(FrameStats::median_by_frame_time(runs(&[0.7])).frame_seconds, 0.7);
    }
}
