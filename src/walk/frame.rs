//! One walkthrough frame in any mode: `brute` and `frustum` straight from the raster core,
//! `overlay` from the PVS lookup (docs/METHOD.md §5) — falling back to `frustum`, and saying so,
//! where the database has nothing for the eye.

use std::time::Instant;

use serde::Serialize;

use super::visible::{Fallback, Lookup, PvsRuntime, PvsStats};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::gpu::{RasterMode, RasterStats, Renderer};
use crate::tracer::Frame;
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
    /// PVS lookup and culling on the CPU (overlay only).
    pub cpu_cull_seconds: f64,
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

/// The raster core plus, for overlay frames, a loaded PVS database.
pub struct WalkRenderer<'w> {
    pub world: &'w World,
    pub renderer: Renderer,
    pub pvs: Option<PvsRuntime>,
}

impl<'w> WalkRenderer<'w> {
    pub fn new(world: &'w World, renderer: Renderer, pvs: Option<PvsRuntime>) -> Self {
        WalkRenderer { world, renderer, pvs }
    }

    /// Draws one frame (no readback).
    pub fn draw(&mut self, camera: &Camera, depth: u32, mode: FrameMode) -> Result<FrameStats> {
        let start = Instant::now();
        let (raster, pvs, fallback) = match mode {
            FrameMode::Brute => (self.renderer.draw(camera, depth, RasterMode::Brute)?, None, None),
            FrameMode::Frustum => (self.renderer.draw(camera, depth, RasterMode::Frustum)?, None, None),
            FrameMode::Overlay => {
                let runtime = self
                    .pvs
                    .as_ref()
                    .ok_or(Error::Param { field: "pvs", message: "overlay frames need a PVS database".into() })?;
                // (A non-finite eye is outside every cell: the frustum draw rejects the camera.)
                match runtime.lookup(&self.world.scene, camera) {
                    Lookup::Sets(sets, stats) => (self.renderer.draw_visible(camera, depth, &sets)?, Some(stats), None),
                    Lookup::Fallback(why) => (self.renderer.draw(camera, depth, RasterMode::Frustum)?, None, Some(why)),
                }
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
