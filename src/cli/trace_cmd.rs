use std::path::PathBuf;

use crate::cli::io::say;
use clap::Args;
use serde::Serialize;

use super::CameraArgs;
use crate::bvh::BvhKind;
use crate::cli::parse::named;
use crate::error::Result;
use crate::output::guard::{check_outputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::{write_frame, write_json, FrameHeader, FRAME_FILES};
use crate::tracer::{trace_frame, TraceStats};
use crate::world::{PrepareOptions, PrepareReport, World};

#[derive(Args, Debug)]
pub struct TraceArgs {
    pub manifest: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Maximum number of mirror bounces.
    #[arg(long, default_value_t = 3, allow_hyphen_values = true)]
    pub depth: u32,
    /// BVH kind.
    #[arg(long, default_value_t = BvhKind::Bvh2, value_parser = named::<BvhKind>())]
    pub bvh: BvhKind,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct TraceReport<'a> {
    #[serde(flatten)]
    header: FrameHeader<'a>,
    depth: u32,
    bvh_triangles: usize,
    prepare: &'a PrepareReport,
    trace: &'a TraceStats,
    layers: Vec<LayerSummary>,
}

#[derive(Serialize)]
struct LayerSummary {
    layer: usize,
    covered_pixels: usize,
    distinct_ids: usize,
}

pub fn run(a: TraceArgs) -> Result<()> {
    check_outputs(&scene_inputs(&a.manifest), &[Output::folder("out", &a.out)])?;
    // The frame folder is replaced as one unit, locked against another writer from here on.
    let unit = FolderUnit::begin("out", &a.out, FRAME_FILES)?;
    let scene = crate::scene::load_scene(&a.manifest)?;
    let (camera, view) = a.camera.camera(&scene)?;
    crate::tracer::frame::check_trace(&camera, a.depth)?;
    let world = World::prepare(scene, &PrepareOptions { bvh: a.bvh, ..Default::default() })?;
    let (frame, stats) = trace_frame(&world, &camera, a.depth);
    write_frame(unit.path(), &frame)?;
    let layers = frame
        .ids
        .iter()
        .enumerate()
        .map(|(k, ids)| {
            let set: std::collections::BTreeSet<u32> = ids.iter().copied().filter(|&i| i != 0).collect();
            LayerSummary { layer: k, covered_pixels: ids.iter().filter(|&&i| i != 0).count(), distinct_ids: set.len() }
        })
        .collect();
    let report = TraceReport {
        header: FrameHeader::new("mirrorvis trace", &world.scene, &view, &camera),
        depth: a.depth,
        bvh_triangles: world.bvh.triangle_count(),
        prepare: &world.prepare,
        trace: &stats,
        layers,
    };
    write_json(&unit.path().join("stats.json"), &report)?;
    unit.commit()?;
    say!(
        "traced {}x{} ({} rays) in {:.3} s: {:.2} Mrays/s on {} threads -> {}",
        camera.width,
        camera.height,
        stats.rays,
        stats.seconds,
        stats.mrays_per_second,
        stats.threads,
        a.out.display()
    );
    Ok(())
}
