use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::CameraArgs;
use crate::error::Result;
use crate::gpu::{AdapterReport, GpuContext, RasterMode, RasterStats, Renderer};
use crate::output::{write_frame, write_json, FrameHeader};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct RenderArgs {
    pub manifest: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// brute: every mirror, no culling; frustum: the same with frustum culling.
    #[arg(long, value_enum, default_value_t = RasterMode::Brute)]
    pub mode: RasterMode,
    /// Maximum number of mirror bounces (at most 4).
    #[arg(long, default_value_t = 3)]
    pub depth: u32,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct RenderReport<'a> {
    #[serde(flatten)]
    header: FrameHeader<'a>,
    adapter: &'a AdapterReport,
    raster: &'a RasterStats,
    scene_triangles: u32,
}

pub fn run(a: RenderArgs) -> Result<()> {
    let scene = crate::scene::load_scene(&a.manifest)?;
    let (camera, view) = a.camera.camera(&scene)?;
    let world = World::prepare(scene, &PrepareOptions::default())?;
    let ctx = GpuContext::new()?;
    let mut renderer = Renderer::new(ctx, &world)?;
    // A warm-up frame first, so that the reported times exclude pipeline compilation.
    renderer.render(&camera, a.depth, a.mode)?;
    let (frame, stats) = renderer.render(&camera, a.depth, a.mode)?;
    write_frame(&a.out, &frame)?;
    let report = RenderReport {
        header: FrameHeader::new("mirrorvis render", &world.scene, &view, &camera),
        adapter: &renderer.ctx.report,
        raster: &stats,
        scene_triangles: renderer.scene.triangle_count,
    };
    write_json(&a.out.join("stats.json"), &report)?;
    eprintln!(
        "rendered {}x{} on {} ({}): {} direct + {} reflected triangles, {:.1} ms -> {}",
        camera.width,
        camera.height,
        renderer.ctx.report.name,
        renderer.ctx.report.backend,
        stats.triangles_direct,
        stats.triangles_reflected,
        stats.wall_seconds * 1e3,
        a.out.display()
    );
    Ok(())
}
