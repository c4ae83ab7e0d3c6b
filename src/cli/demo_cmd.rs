//! `mirrorvis demo`: the whole pipeline on the built-in paper-hall — bake (cached), overlay
//! frames of the six views against the ray tracer and brute force, Table 1, and a report.

use crate::cli::io::{outln, say};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::bake::{cached_bake, SourceChoice};
use crate::cli::parse::named;
use crate::cli::parse::{parse_size, parse_size_flag};
use crate::compare::{flip_heatmap, FrameComparison};
use crate::error::Result;
use crate::gpu::{GpuContext, Renderer};
use crate::output::guard::{check_outputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::{sheet, srgb8, write_json, write_png_rgb8};
use crate::pvs::{BakeParams, Preset};
use crate::scene::manifest::Manifest;
use crate::util::write_atomic;
use crate::verify::{decompose_view, ErrorDecomposition};
use crate::walk::{table1, PvsRuntime, WalkRenderer};
use crate::world::{PrepareOptions, World};

/// The built-in default scene.
const PAPER_HALL: &str = include_str!("../../scenes/paper-hall/scene.toml");

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Another scene instead of the built-in paper-hall.
    #[arg(long)]
    pub manifest: Option<PathBuf>,
    #[arg(long, default_value_t = Preset::default_for_cli(), value_parser = named::<Preset>())]
    pub preset: Preset,
    /// Who renders the bake's ID buffers (auto: rays on a CPU adapter, where they are faster).
    #[arg(long, default_value_t = SourceChoice::Auto, value_parser = named::<SourceChoice>())]
    pub source: SourceChoice,
    /// Size of the compared frames.
    #[arg(long, default_value = "640x480")]
    pub size: String,
    /// Size of the Table 1 frames.
    #[arg(long, default_value = "1024x768")]
    pub table_size: String,
    #[arg(long, default_value = "mirrorvis-out")]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct ViewAccuracy {
    view: String,
    #[serde(flatten)]
    errors: ErrorDecomposition,
    image: String,
}

#[derive(Serialize)]
struct DemoReport<'a> {
    scene: &'a str,
    adapter: &'a str,
    bake_from_cache: bool,
    bake_seconds: f64,
    bake_report: &'a Option<crate::bake::BakeReport>,
    database: String,
    views: &'a [ViewAccuracy],
    table1: &'a table1::Table1,
    seconds: f64,
}

fn load_world(a: &DemoArgs) -> Result<World> {
    match &a.manifest {
        Some(m) => World::load(m, &PrepareOptions::default()),
        None => {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall");
            let manifest = Manifest::from_str(PAPER_HALL, &dir.join("scene.toml"))?;
            World::prepare(crate::scene::build_scene(&manifest, &dir, None)?, &PrepareOptions::default())
        }
    }
}

pub fn run(a: DemoArgs) -> Result<()> {
    let start = Instant::now();
    let inputs = a.manifest.as_deref().map(scene_inputs).unwrap_or_default();
    check_outputs(&inputs, &[Output::folder("out", &a.out)])?;
    // The report, its tables and its images are replaced together, as one folder.
    let unit = FolderUnit::begin("out", &a.out, &["report.md", "table1.md", "table1.json", "report.json", "views"])?;
    let out = unit.path().to_path_buf();
    let (w, h) = parse_size(&a.size)?;
    let table_size = parse_size_flag("--table-size", &a.table_size)?;
    crate::budget::check_frame("size", w, h, 2)?;
    crate::budget::check_frame("table_size", table_size.0, table_size.1, 2)?;
    if let Some(m) = &a.manifest {
        // The tolerances every view is classified with, checked before any work.
        crate::compare::tolerance::Tolerances::classify_beside(m)?;
    }
    let world = load_world(&a)?;
    let scene = &world.scene;
    say!(
        "scene {}: {} polygons, {} mirrors, {} views",
        scene.name,
        scene.polygon_count(),
        scene.mirrors.len(),
        scene.views.len()
    );

    let params = BakeParams::for_scene(a.preset, scene);
    let cache = crate::diffuse::cache::default_cache_dir();
    let bake_start = Instant::now();
    let baked = cached_bake(&world, &params, a.source, &cache, true)?;
    let bake_seconds = bake_start.elapsed().as_secs_f64();
    say!(
        "{} {} ({:.1} s)",
        if baked.from_cache { "PVS from cache" } else { "baked" },
        baked.path.display(),
        bake_seconds
    );
    let database = baked.path.display().to_string();
    let pvs = PvsRuntime::new(scene, baked.db)?;
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, Some(pvs));
    let adapter = walk.renderer.ctx.report.label();

    let views_dir = out.join("views");
    let mut accuracy = Vec::new();
    for (name, view) in &scene.views {
        let camera = view.camera(w, h, scene.near);
        let (errors, frames, stats) = decompose_view(&mut walk, &camera)?;
        let heat = flip_heatmap(&frames.truth, &frames.overlay);
        let (ov, tr) = (srgb8(&frames.overlay), srgb8(&frames.truth));
        let c = &errors.total;
        let (sw, sh, px) = sheet::tile(&[&ov, &tr, &heat], w, h, 3, 1);
        let image = format!("views/{name}.png");
        write_png_rgb8(&views_dir.join(format!("{name}.png")), sw, sh, &px)?;
        say!(
            "{name:>14}: overlay vs tracer unexplained {:.1e} / {:.1e}, FLIP {:.4}; {} + {} polygons{}",
            c.layers[0].unexplained_rate,
            c.layers.get(1).map_or(0.0, |l| l.unexplained_rate),
            c.flip_mean,
            stats.polygons_direct,
            stats.polygons_reflected,
            stats.fallback.as_ref().map_or(String::new(), |f| format!(" (fallback: {f})"))
        );
        accuracy.push(ViewAccuracy { view: name.clone(), errors, image });
    }
    let views: Vec<_> = scene.views.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let t1 = table1::measure(&mut walk, &views, table_size, 1, 3)?;
    let t1_md = t1.markdown();
    outln!("\n{t1_md}");

    let mut md = format!(
        "# mirrorvis demo — {}\n\n{} polygons, {} mirrors; adapter {adapter}. PVS: `{database}` ({}).\n\n",
        scene.name,
        scene.polygon_count(),
        scene.mirrors.len(),
        if baked.from_cache { "from the cache".to_string() } else { format!("baked in {bake_seconds:.1} s") }
    );
    md += "## Accuracy (one bounce)\n\nUnexplained ID mismatch per layer (direct / reflected), FLIP mean and PSNR of colour. *total* = overlay vs ray tracer; *PVS* = overlay vs brute force (what the sampled PVS missed); *raster* = brute force vs ray tracer.\n\n| view | total L0 | total L1 | FLIP | PSNR dB | PVS L0 | PVS L1 | raster L0 | raster L1 |\n|---|---|---|---|---|---|---|---|---|\n";
    let l = |c: &FrameComparison, k: usize| c.layers.get(k).map_or(0.0, |l| l.unexplained_rate);
    for v in &accuracy {
        let (t, p, r) = (&v.errors.total, &v.errors.pvs, &v.errors.raster);
        let _ = writeln!(
            md,
            "| {} | {:.1e} | {:.1e} | {:.4} | {:.1} | {:.1e} | {:.1e} | {:.1e} | {:.1e} |",
            v.view,
            l(t, 0),
            l(t, 1),
            t.flip_mean,
            t.psnr_db,
            l(p, 0),
            l(p, 1),
            l(r, 0),
            l(r, 1)
        );
    }
    md += "\n## Table 1\n\n";
    md += &t1_md;
    md += "\n## Frames\n\nEach image: overlay | ray-traced ground truth | FLIP difference.\n\n";
    for v in &accuracy {
        let _ = writeln!(md, "### {}\n\n![{}]({})\n", v.view, v.view, v.image);
    }
    let seconds = start.elapsed().as_secs_f64();
    let _ = writeln!(md, "Demo run time: {seconds:.1} s.");
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    write_atomic(&out.join("table1.md"), t1_md.as_bytes())?;
    write_json(&out.join("table1.json"), &t1)?;
    write_json(
        &out.join("report.json"),
        &DemoReport {
            scene: &scene.name,
            adapter: &adapter,
            bake_from_cache: baked.from_cache,
            bake_seconds,
            bake_report: &baked.report,
            database,
            views: &accuracy,
            table1: &t1,
            seconds,
        },
    )?;
    unit.commit()?;
    say!("demo finished in {seconds:.1} s -> {}", a.out.join("report.md").display());
    Ok(())
}
