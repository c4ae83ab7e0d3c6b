use std::path::PathBuf;

use clap::Args;

use crate::bake::SourceChoice;
use crate::cli::parse::named;
use crate::cli::parse::parse_size;
use crate::error::Result;
use crate::gpu::{GpuContext, Renderer};
use crate::output::write_json;
use crate::util::write_atomic;
use crate::verify::sweep::{default_densities, markdown, plot_svg, sweep, Density};
use crate::verify::VerifyOptions;
use crate::walk::WalkRenderer;
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct SweepArgs {
    pub manifest: PathBuf,
    /// Densities `name:samples=S,px=P,face=G,mirror=Q,patch=N;…` (default: six, from 8 samples
    /// at 4 px per patch to the paper's and a coarser grid).
    #[arg(long, value_delimiter = ';')]
    pub densities: Vec<String>,
    #[arg(long, default_value_t = SourceChoice::Auto, value_parser = named::<SourceChoice>())]
    pub source: SourceChoice,
    /// Random views per verify, on top of the named ones.
    #[arg(long, default_value_t = 2)]
    pub views: u32,
    #[arg(long, default_value = "320x240")]
    pub size: String,
    #[arg(long, default_value_t = 48)]
    pub set_samples: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write sweep.md, time-vs-error.svg and speedup-vs-error.svg here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

pub fn run(a: SweepArgs) -> Result<()> {
    let world = World::load(&a.manifest, &PrepareOptions::default())?;
    let densities: Vec<Density> = if a.densities.is_empty() {
        default_densities(&world.scene)
    } else {
        a.densities.iter().map(|d| Density::parse(d, &world.scene)).collect::<Result<_>>()?
    };
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, None);
    let o = VerifyOptions {
        random_views: a.views,
        seed: a.seed,
        size: parse_size(&a.size)?,
        set_samples: a.set_samples,
        rays_per_beam: 2048,
        repeats: 3,
    };
    let rows = sweep(&mut walk, &densities, &o, a.source, &crate::diffuse::cache::default_cache_dir(), true)?;
    let md = markdown(&world.scene.name, &rows);
    println!("{md}");
    if let Some(j) = &a.json {
        write_json(j, &rows)?;
    }
    if let Some(dir) = &a.plot {
        write_atomic(&dir.join("sweep.md"), md.as_bytes())?;
        let t: Vec<_> = rows
            .iter()
            .map(|r| (r.bake_seconds, r.summary.pvs_pixel_error, r.density.name.clone(), r.pareto_bake_time))
            .collect();
        write_atomic(
            &dir.join("time-vs-error.svg"),
            plot_svg(
                &format!("{}: bake time against PVS pixel error", world.scene.name),
                "bake seconds",
                "PVS pixel error",
                &t,
            )
            .as_bytes(),
        )?;
        let s: Vec<_> = rows
            .iter()
            .map(|r| (r.summary.speedup_vs_brute, r.summary.pvs_pixel_error, r.density.name.clone(), r.pareto_speedup))
            .collect();
        write_atomic(
            &dir.join("speedup-vs-error.svg"),
            plot_svg(
                &format!("{}: frame speed-up against PVS pixel error", world.scene.name),
                "speed-up of overlay over brute force",
                "PVS pixel error",
                &s,
            )
            .as_bytes(),
        )?;
    }
    Ok(())
}
