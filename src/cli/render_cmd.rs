use std::path::PathBuf;

use crate::cli::io::say;
use clap::Args;
use serde::Serialize;

use super::CameraArgs;
use crate::cli::parse::named;
use crate::error::Result;
use crate::gpu::{AdapterReport, GpuContext, Renderer};
use crate::output::guard::{check_outputs, pvs_inputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::{write_frame, write_json, FrameHeader, FRAME_FILES};
use crate::walk::{FrameMode, FrameStats, PvsRuntime, WalkRenderer};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct RenderArgs {
    pub manifest: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// brute: every mirror, no culling; frustum: the same with frustum culling; overlay: only
    /// the baked PVS (needs --pvs); ideal: exactly what the tracer sees; occlusion: frustum and
    /// two-phase hierarchical-Z occlusion culling; overlay-occlusion: the PVS, then occlusion
    /// culling (needs --pvs). Occlusion frames get the history of two frames before them at the
    /// same camera (a camera at rest).
    #[arg(long, default_value_t = FrameMode::Brute, value_parser = named::<FrameMode>())]
    pub mode: FrameMode,
    /// The PVS database (`mirrorvis bake`) for --mode overlay and overlay-occlusion.
    #[arg(long)]
    pub pvs: Option<PathBuf>,
    /// Maximum number of mirror bounces (at most 4).
    #[arg(long, default_value_t = 3, allow_hyphen_values = true)]
    pub depth: u32,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct RenderReport<'a> {
    #[serde(flatten)]
    header: FrameHeader<'a>,
    adapter: &'a AdapterReport,
    frame: &'a FrameStats,
    scene_triangles: u32,
}

pub fn run(a: RenderArgs) -> Result<()> {
    let mut inputs = scene_inputs(&a.manifest);
    inputs.extend(a.pvs.iter().flat_map(|p| pvs_inputs(p)));
    check_outputs(&inputs, &[Output::folder("out", &a.out)])?;
    crate::gpu::frame::check_depth(a.depth)?;
    if a.mode.needs_pvs() && a.pvs.is_none() {
        return Err(crate::Error::Usage(format!(
            "--mode {} needs --pvs FILE (bake one with `mirrorvis bake`)",
            a.mode
        )));
    }
    let scene = crate::scene::load_scene(&a.manifest)?;
    let (camera, view) = a.camera.camera(&scene)?;
    crate::budget::check_frame("size", camera.width, camera.height, a.depth + 1)?;
    let world = World::prepare(scene, &PrepareOptions::default())?;
    let pvs = match (&a.pvs, a.mode) {
        (Some(p), _) => Some(PvsRuntime::load(&world.scene, p)?),
        (None, mode) if mode.needs_pvs() => {
            return Err(crate::Error::Usage(format!("--mode {mode} needs --pvs FILE (bake one with `mirrorvis bake`)")))
        }
        (None, _) => None,
    };
    let unit = FolderUnit::begin("out", &a.out, FRAME_FILES)?;
    let ctx = GpuContext::new()?;
    let mut walk = WalkRenderer::new(&world, Renderer::new(ctx, &world)?, pvs);
    // A warm-up frame first, so that the reported times exclude pipeline compilation; occlusion
    // culling's history needs two (stats.json says whose history the frame had).
    for _ in 0..if a.mode.occludes() { 2 } else { 1 } {
        walk.render(&camera, a.depth, a.mode)?;
    }
    let (frame, stats) = walk.render(&camera, a.depth, a.mode)?;
    let renderer = &walk.renderer;
    write_frame(unit.path(), &frame)?;
    let report = RenderReport {
        header: FrameHeader::new("mirrorvis render", &world.scene, &view, &camera),
        adapter: &renderer.ctx.report,
        frame: &stats,
        scene_triangles: renderer.scene.triangle_count,
    };
    write_json(&unit.path().join("stats.json"), &report)?;
    unit.commit()?;
    say!(
        "rendered {}x{} {} on {}: {} polygons direct + {} through mirrors, {} triangles, {:.1} ms -> {}",
        camera.width,
        camera.height,
        stats.mode,
        renderer.ctx.report.label(),
        stats.polygons_direct,
        stats.polygons_reflected,
        stats.triangles_submitted,
        stats.frame_seconds * 1e3,
        a.out.display()
    );
    if let Some(f) = &stats.fallback {
        say!("fallback to frustum mode: {f}");
    }
    Ok(())
}
