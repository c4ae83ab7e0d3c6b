use std::path::PathBuf;

use crate::cli::io::outln;
use clap::Args;

use crate::cli::parse::{check_count, parse_size};
use crate::output::guard::{check_outputs, pvs_inputs, scene_inputs, Output};
use crate::output::write::FolderUnit;

/// Timed frames per view and mode at most: the median of a thousand is as good as of more.
pub(super) const MAX_REPEATS: u32 = 1000;
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, Renderer};
use crate::output::write_json;
use crate::util::write_atomic;
use crate::walk::{table1, PvsRuntime, WalkRenderer};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct Table1Args {
    pub manifest: PathBuf,
    /// The PVS database (`mirrorvis bake`).
    #[arg(long)]
    pub pvs: PathBuf,
    #[arg(long, default_value = "1024x768")]
    pub size: String,
    /// Mirror bounces (the paper draws one).
    #[arg(long, default_value_t = 1)]
    pub depth: u32,
    /// Timed rounds per view at least (one frame of every mode each, interleaved; the median is
    /// reported), after a warm-up frame of each; short frames get more, up to 0.5 s a view.
    #[arg(long, default_value_t = 5)]
    pub repeats: u32,
    /// Write table1.json and table1.md into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: Table1Args) -> Result<()> {
    let mut inputs = scene_inputs(&a.manifest);
    inputs.extend(pvs_inputs(&a.pvs));
    let outputs: Vec<Output> = a.out.iter().map(|d| Output::folder("out", d)).collect();
    check_outputs(&inputs, &outputs)?;
    let unit = a.out.as_deref().map(|d| FolderUnit::begin("out", d, &["table1.json", "table1.md"])).transpose()?;
    let size = parse_size(&a.size)?;
    check_count("--repeats", a.repeats, MAX_REPEATS)?;
    crate::gpu::frame::check_depth(a.depth)?;
    crate::budget::check_frame("size", size.0, size.1, a.depth + 1)?;
    let world = World::load(&a.manifest, &PrepareOptions::default())?;
    if world.scene.views.is_empty() {
        return Err(Error::Usage(format!("scene '{}' has no named views", world.scene.name)));
    }
    let pvs = PvsRuntime::load(&world.scene, &a.pvs)?;
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, Some(pvs));
    let views: Vec<_> = world.scene.views.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let t = table1::measure(&mut walk, &views, size, a.depth, a.repeats)?;
    let md = t.markdown();
    outln!("{md}");
    if let Some(unit) = unit {
        write_json(&unit.path().join("table1.json"), &t)?;
        write_atomic(&unit.path().join("table1.md"), md.as_bytes())?;
        unit.commit()?;
    }
    Ok(())
}
