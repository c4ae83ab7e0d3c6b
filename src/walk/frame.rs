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
        let cpu_cull_seconds = pvs.as_ref().map_or(0.0, |p| p.cull_seconds);
        // What was submitted, in every mode (for overlay: the sets' polygons that have triangles).
        let (polygons_direct, polygons_reflected) = (raster.polygons_direct, raster.polygons_reflected);
        Ok(FrameStats {
            mode,
            polygons_direct,
            polygons_reflected,
            polygons_drawn: polygons_direct + polygons_reflected,
            triangles_submitted: raster.triangles_direct + raster.triangles_reflected,
            cpu_cull_seconds,
            gpu_wall_seconds: raster.wall_seconds,
            gpu_seconds: raster.gpu_seconds,
            frame_seconds: start.elapsed().as_secs_f64(),
            fallback,
            pvs,
            raster,
        })
    }

    /// Times one frame: a warm-up draw (pipeline compilation is not a frame's cost), then the
    /// median by frame time of `repeats` draws.
    pub fn timed_draw(&mut self, camera: &Camera, depth: u32, mode: FrameMode, repeats: u32) -> Result<FrameStats> {
        self.draw(camera, depth, mode)?;
        let mut runs = (0..repeats.max(1)).map(|_| self.draw(camera, depth, mode)).collect::<Result<Vec<_>>>()?;
        runs.sort_by(|a, b| a.frame_seconds.total_cmp(&b.frame_seconds));
        Ok(runs.swap_remove(runs.len() / 2))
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
