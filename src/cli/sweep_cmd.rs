use std::path::PathBuf;

use crate::cli::io::outln;
use clap::Args;

use crate::bake::SourceChoice;
use crate::cli::parse::named;
use crate::cli::parse::{check_count, parse_size};
use crate::error::Result;
use crate::gpu::{GpuContext, Renderer};
use crate::output::guard::{check_outputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::write_json_report;
use crate::util::write_atomic;
use crate::verify::plot::plot_svg;
use crate::verify::sweep::{default_densities, markdown, sweep, Density, SweepRow};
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
    /// Write sweep.md, time-vs-error.svg, polygons-vs-error.svg and speedup-vs-error.svg here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

pub fn run(a: SweepArgs) -> Result<()> {
    let mut outputs: Vec<Output> = a.json.iter().map(|j| Output::report("json", j)).collect();
    outputs.extend(a.plot.iter().map(|d| Output::folder("plot", d)));
    check_outputs(&scene_inputs(&a.manifest), &outputs)?;
    let plot_unit = a
        .plot
        .as_deref()
        .map(|d| {
            FolderUnit::begin(
                "plot",
                d,
                &["sweep.md", "time-vs-error.svg", "polygons-vs-error.svg", "speedup-vs-error.svg"],
            )
        })
        .transpose()?;
    let size = parse_size(&a.size)?;
    check_count("--set-samples", a.set_samples, 1 << 20)?;
    crate::budget::check_frame("size", size.0, size.1, 2)?;
    let scene = crate::scene::load_scene(&a.manifest)?;
    let densities: Vec<Density> = if a.densities.is_empty() {
        default_densities(&scene)
    } else {
        a.densities.iter().map(|d| Density::parse(d, &scene)).collect::<Result<_>>()?
    };
    // Every density's parameters and budget before the first bake, not after hours of them.
    for d in &densities {
        density_params(d, &scene)?.validate_budget(scene.mirrors.len()).map_err(|e| in_density(d, e))?;
    }
    let world = World::prepare(scene, &PrepareOptions::default())?;
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, None);
    let o = VerifyOptions {
        random_views: a.views,
        seed: a.seed,
        size,
        set_samples: a.set_samples,
        rays_per_beam: 2048,
        repeats: 3,
    };
    let rows = sweep(&mut walk, &densities, &o, a.source, &crate::diffuse::cache::default_cache_dir(), true)?;
    let md = markdown(&world.scene.name, &rows);
    outln!("{md}");
    if let Some(j) = &a.json {
        write_json_report(j, &rows)?;
    }
    if let Some(unit) = plot_unit {
        let dir = unit.path();
        write_atomic(&dir.join("sweep.md"), md.as_bytes())?;
        // Both plots put the PVS pixel error on y; x and the Pareto flag differ.
        let plot = |file: &str, what: &str, x_label: &str, x: fn(&SweepRow) -> (f64, bool)| {
            let points: Vec<_> = rows
                .iter()
                .map(|r| {
                    let (x, front) = x(r);
                    (x, r.summary.pvs_pixel_error, r.density.name.clone(), front)
                })
                .collect();
            let title = format!("{}: {what} against PVS pixel error", world.scene.name);
            write_atomic(&dir.join(file), plot_svg(&title, x_label, "PVS pixel error", &points).as_bytes())
        };
        plot("time-vs-error.svg", "bake time", "bake seconds", |r| (r.bake_seconds, r.pareto_bake_time))?;
        plot("polygons-vs-error.svg", "polygons drawn", "polygons the overlay draws (mean over views)", |r| {
            (r.summary.polygons_drawn, r.pareto_polygons)
        })?;
        plot("speedup-vs-error.svg", "frame speed-up", "speed-up of overlay over brute force", |r| {
            (r.summary.speedup_vs_brute, r.pareto_speedup)
        })?;
        unit.commit()?;
    }
    Ok(())
}

/// A density's bake parameters, refusing a face resolution that overflows u32.
fn density_params(d: &Density, scene: &crate::scene::Scene) -> Result<crate::pvs::BakeParams> {
    if d.face_grid.checked_mul(d.px_per_patch).is_none() {
        return Err(crate::Error::Param {
            field: "densities",
            message: format!("'{}': face={} × px={} overflows", d.name, d.face_grid, d.px_per_patch),
        });
    }
    Ok(d.params(scene))
}

/// A bake parameter's error, said as the density (`--densities`) that set it.
fn in_density(d: &Density, e: crate::Error) -> crate::Error {
    match e {
        crate::Error::Param { field, message } => {
            crate::Error::Param { field: "densities", message: format!("'{}': {field} {message}", d.name) }
        }
        other => other,
    }
}
