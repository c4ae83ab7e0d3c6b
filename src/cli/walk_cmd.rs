use crate::cli::io::say;
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::cli::parse::named;
use crate::cli::parse::{check_count, parse_size};
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, Renderer};
use crate::output::guard::{check_outputs, pvs_inputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::{sheet, srgb8, write_json, write_png_rgb8};
use crate::util::write_atomic;
use crate::walk::path::path_views;
use crate::walk::{FrameMode, FrameStats, PvsRuntime, WalkRenderer};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct WalkArgs {
    pub manifest: PathBuf,
    /// The PVS database (`mirrorvis bake`); needed for --mode overlay.
    #[arg(long)]
    pub pvs: Option<PathBuf>,
    /// A camera path named in the manifest (`[paths.NAME]`).
    #[arg(long)]
    pub path: String,
    /// How frames are culled (render --help); occlusion modes carry their history from frame
    /// to frame along the path.
    #[arg(long, default_value_t = FrameMode::Overlay, value_parser = named::<FrameMode>())]
    pub mode: FrameMode,
    #[arg(long, default_value = "640x480")]
    pub size: String,
    /// Mirror bounces (the paper draws one).
    #[arg(long, default_value_t = 1)]
    pub depth: u32,
    /// Frames in the contact sheet (sampled evenly along the path).
    #[arg(long, default_value_t = 16)]
    pub sheet_frames: u32,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct WalkReport<'a> {
    tool: &'static str,
    scene: &'a str,
    path: &'a str,
    adapter: &'a str,
    width: u32,
    height: u32,
    depth: u32,
    frames: &'a [FrameStats],
    mean_frame_seconds: f64,
    fallback_frames: usize,
}

pub fn run(a: WalkArgs) -> Result<()> {
    let mut inputs = scene_inputs(&a.manifest);
    inputs.extend(a.pvs.iter().flat_map(|p| pvs_inputs(p)));
    check_outputs(&inputs, &[Output::folder("out", &a.out)])?;
    let (w, h) = parse_size(&a.size)?;
    crate::gpu::frame::check_depth(a.depth)?;
    check_count("--sheet-frames", a.sheet_frames, 1024)?;
    if a.mode.needs_pvs() && a.pvs.is_none() {
        return Err(Error::Usage(format!("--mode {} needs --pvs FILE (bake one with `mirrorvis bake`)", a.mode)));
    }
    crate::budget::check_frame("size", w, h, a.depth + 1)?;
    let world = World::load(&a.manifest, &PrepareOptions::default())?;
    let scene = &world.scene;
    let path = scene.paths.get(&a.path).ok_or_else(|| {
        let known: Vec<&str> = scene.paths.keys().map(String::as_str).collect();
        Error::Usage(format!(
            "scene '{}' has no camera path named '{}' (paths: {})",
            scene.name,
            a.path,
            if known.is_empty() { "none".into() } else { known.join(", ") }
        ))
    })?;
    let pvs = match (&a.pvs, a.mode) {
        (Some(p), _) => Some(PvsRuntime::load(scene, p)?),
        (None, mode) if mode.needs_pvs() => {
            return Err(Error::Usage(format!("--mode {mode} needs --pvs FILE (bake one with `mirrorvis bake`)")))
        }
        (None, _) => None,
    };
    // The whole folder (frames, CSV, JSON, contact sheet) is replaced as one unit.
    let unit = FolderUnit::begin("out", &a.out, &["stats.csv", "stats.json", "contact.png", "frames"])?;
    let out = unit.path().to_path_buf();
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, pvs);
    let views = path_views(path);
    let frames_dir = out.join("frames");
    let bar = ProgressBar::new(views.len() as u64);
    bar.set_style(ProgressStyle::with_template("walk {bar:30} {pos}/{len} frames  {msg}  eta {eta}").unwrap());
    let sheet_every = (views.len() as u32 / a.sheet_frames.max(1)).max(1) as usize;
    let (mut stats, mut sheet_images) = (Vec::new(), Vec::new());
    // Warm-up: pipeline compilation is not a frame's cost.
    walk.draw(&views[0].camera(w, h, scene.near), a.depth, a.mode)?;
    for (i, v) in views.iter().enumerate() {
        let camera = v.camera(w, h, scene.near);
        let (frame, s) = walk.render(&camera, a.depth, a.mode)?;
        let rgb = srgb8(&frame);
        write_png_rgb8(&frames_dir.join(format!("frame_{i:04}.png")), w, h, &rgb)?;
        if i % sheet_every == 0 && sheet_images.len() < a.sheet_frames as usize {
            sheet_images.push(rgb);
        }
        bar.set_message(format!("{} polygons, {:.1} ms", s.polygons_drawn, s.frame_seconds * 1e3));
        stats.push(s);
        bar.inc(1);
    }
    bar.finish_and_clear();
    // CPU and GPU apart: the frame's whole CPU work, its lookup alone, the GPU's timestamped
    // passes (empty where the adapter has no timestamps) and the wall time to completion.
    let mut csv = String::from("frame,mode,polygons_direct,polygons_reflected,polygons_drawn,triangles_submitted,cpu_ms,cpu_cull_ms,upload_bytes,gpu_ms,gpu_wall_ms,frame_ms,fallback\n");
    for (i, s) in stats.iter().enumerate() {
        let _ = writeln!(
            csv,
            "{i},{},{},{},{},{},{:.3},{:.3},{},{},{:.3},{:.3},{}",
            s.mode,
            s.polygons_direct,
            s.polygons_reflected,
            s.polygons_drawn,
            s.triangles_submitted,
            s.cpu_seconds * 1e3,
            s.cpu_cull_seconds * 1e3,
            s.upload_bytes,
            s.gpu_seconds.map_or(String::new(), |g| format!("{:.3}", g * 1e3)),
            s.gpu_wall_seconds * 1e3,
            s.frame_seconds * 1e3,
            s.fallback.map_or(String::new(), |f| f.to_string()).replace(',', ";")
        );
    }
    write_atomic(&out.join("stats.csv"), csv.as_bytes())?;
    let refs: Vec<&[u8]> = sheet_images.iter().map(|v| v.as_slice()).collect();
    let (sw, sh, px) = sheet::tile(&refs, w, h, 4, (w / 320).max(1));
    write_png_rgb8(&out.join("contact.png"), sw, sh, &px)?;
    let mean = stats.iter().map(|s| s.frame_seconds).sum::<f64>() / stats.len().max(1) as f64;
    let fallback_frames = stats.iter().filter(|s| s.fallback.is_some()).count();
    write_json(
        &out.join("stats.json"),
        &WalkReport {
            tool: "mirrorvis walk",
            scene: &scene.name,
            path: &a.path,
            adapter: &walk.renderer.ctx.report.label(),
            width: w,
            height: h,
            depth: a.depth,
            frames: &stats,
            mean_frame_seconds: mean,
            fallback_frames,
        },
    )?;
    unit.commit()?;
    say!(
        "walked '{}': {} frames, mean {:.1} ms/frame ({} in frustum fallback) -> {}",
        a.path,
        stats.len(),
        mean * 1e3,
        fallback_frames,
        a.out.display()
    );
    Ok(())
}
