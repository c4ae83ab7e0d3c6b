use std::path::PathBuf;

use crate::cli::io::{outln, say};
use clap::Args;

use crate::bake::{bake_with, write_database, SourceChoice};
use crate::cli::parse::named;
use crate::error::{Error, Result};
use crate::output::guard::{check_outputs, scene_inputs, Output};
use crate::pvs::{BakeParams, Preset, PvsDatabase};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct BakeArgs {
    /// The scene manifest.
    pub manifest: PathBuf,
    #[arg(long, default_value_t = Preset::default_for_cli(), value_parser = named::<Preset>())]
    pub preset: Preset,
    /// View cells NxMxK (default: the manifest's).
    #[arg(long)]
    pub cells: Option<String>,
    /// Face patches per view-box face side (default: the manifest's).
    #[arg(long)]
    pub face_grid: Option<u32>,
    /// ID-buffer resolution per face side (a multiple of the face grid).
    #[arg(long)]
    pub face_res: Option<u32>,
    /// Mirror cells per mirror side (default: the manifest's).
    #[arg(long)]
    pub mirror_grid: Option<u32>,
    /// Half-box patches per face side (default: the manifest's).
    #[arg(long)]
    pub patch_grid: Option<u32>,
    /// Eye points per cell (and per back patch) before convergence may stop sampling.
    #[arg(long)]
    pub min_samples: Option<u32>,
    /// Eye points per cell (and per back patch) at most.
    #[arg(long)]
    pub max_samples: Option<u32>,
    /// Consecutive eye points K over which convergence is judged (default: the preset's).
    #[arg(long)]
    pub stop_after: Option<u32>,
    /// A face (or back patch) is converged once its last K eye points added at most this share
    /// of its entries; 0 = added nothing (default: the preset's).
    #[arg(long)]
    pub stop_growth: Option<f32>,
    /// PVS granularity: polygons per cluster (consecutive ids of one object); a set holding any
    /// of a cluster holds all of it. 0: single polygons (default: the preset's).
    #[arg(long)]
    pub cluster: Option<u32>,
    /// Sub-texel refinement: K × K extra rays in every ID texel whose id differs from a
    /// neighbour's (0: off, one sample per texel; default: the preset's).
    #[arg(long)]
    pub refine: Option<u32>,
    /// Texel jitter: each eye point samples every ID texel at its own point inside it, not at
    /// the centre (default: the preset's).
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    pub jitter: Option<bool>,
    /// Convergence per face patch (a converged patch is no longer sampled) instead of per face
    /// (default: the preset's, per face).
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    pub patch_convergence: Option<bool>,
    /// Global sampling: every ray's hit also counts for the other view cells it crosses
    /// (default: the preset's).
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    pub global: Option<bool>,
    /// Line sampling: rays per face patch (and per back patch and mirror cell) from random
    /// points of the cell, with mutations around what they find (0: off; default: the preset's)
    #[arg(long)]
    pub line_rays: Option<u32>,
    /// Patch-border dilation: an id seen next to a patch border joins the set across it too
    /// (default: the preset's)
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    pub dilate: Option<bool>,
    /// Eye points per back patch of map G at most (default: the preset's; 0: as --max-samples)
    #[arg(long)]
    pub mirror_samples: Option<u32>,
    /// Eye points of the whole F bake, shared by its cells within --min-samples..=--max-samples
    /// (default: the preset's; 0: --max-samples per cell)
    #[arg(long)]
    pub eye_budget: Option<u32>,
    /// Eye points of the whole G bake, shared by the seen mirrors' back patches within
    /// --min-samples..=--mirror-samples (default: the preset's; 0: --mirror-samples per back patch)
    #[arg(long)]
    pub mirror_budget: Option<u32>,
    /// Who renders the bake's ID buffers (auto: rays on a CPU adapter, where they are faster;
    /// the GPU otherwise). The same default as `demo` and `sweep`.
    #[arg(long, default_value_t = SourceChoice::Auto, value_parser = named::<SourceChoice>())]
    pub source: SourceChoice,
    /// Seed of the eye-point sampling (same seed, same file).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The database file; the report goes to FILE.json beside it.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: BakeArgs) -> Result<()> {
    let outputs = [Output::file("out", &a.out), Output::file("out", crate::bake::run::sidecar_path(&a.out))];
    check_outputs(&scene_inputs(&a.manifest), &outputs)?;
    let scene = crate::scene::load_scene(&a.manifest)?;
    let s = &scene;
    let cells = match &a.cells {
        Some(c) => {
            let v: Vec<u32> = c
                .split(['x', 'X'])
                .map(|p| p.trim().parse().map_err(|_| Error::Usage(format!("--cells '{c}': expected NxMxK"))))
                .collect::<Result<_>>()?;
            <[u32; 3]>::try_from(v).map_err(|_| Error::Usage(format!("--cells '{c}': expected NxMxK")))?
        }
        None => s.bake.cells,
    };
    let mut params = BakeParams::preset(
        a.preset,
        cells,
        a.face_grid.unwrap_or(s.bake.face_grid),
        a.mirror_grid.unwrap_or(s.bake.mirror_grid),
        a.patch_grid.unwrap_or(s.bake.patch_grid),
    );
    if let Some(r) = a.face_res {
        params.face_res = r;
    }
    if let Some(k) = a.stop_after {
        params.stop_after = k;
    }
    if let Some(g) = a.stop_growth {
        params.stop_growth = g;
    }
    if let Some(m) = a.min_samples {
        params.min_samples = m;
    }
    if let Some(m) = a.max_samples {
        params.max_samples = m;
    }
    if let Some(c) = a.cluster {
        params.cluster_polygons = c;
    }
    if let Some(k) = a.refine {
        params.refine_rays = k;
    }
    if let Some(j) = a.jitter {
        params.jitter = j;
    }
    if let Some(c) = a.patch_convergence {
        params.patch_convergence = c;
    }
    if let Some(g) = a.global {
        params.global_sampling = g;
    }
    if let Some(n) = a.line_rays {
        params.line_rays = n;
    }
    if let Some(d) = a.dilate {
        params.dilate = d;
    }
    if let Some(n) = a.mirror_samples {
        params.mirror_samples = n;
    }
    if let Some(n) = a.eye_budget {
        params.eye_budget = n;
    }
    if let Some(n) = a.mirror_budget {
        params.mirror_budget = n;
    }
    params.seed = a.seed;
    // Every parameter and the memory its sets take are checked before the scene is prepared.
    params.validate_budget(s.mirrors.len())?;
    let world = World::prepare(scene, &PrepareOptions::default())?;
    let (db, mut report) = bake_with(&world, &params, a.source, true)?;
    write_database(&a.out, db, &world.scene, &mut report)?;
    say!(
        "baked {} cells ({} samples, {} renders) in {:.2} s and {} mirrors ({} renders) in {:.2} s with the {} source ({:.0} renders/s, {:.3} s per cell); {} bytes -> {}",
        report.cells,
        report.samples,
        report.renders,
        report.direct_seconds,
        report.mirrors_seen.len(),
        report.mirror_renders,
        report.mirror_seconds,
        report.source,
        report.renders_per_second,
        report.seconds_per_cell,
        report.database_bytes,
        a.out.display()
    );
    for s in &report.skipped {
        say!("skipped: {s}");
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    pub database: PathBuf,
    /// Check the database against this manifest's scene hash.
    #[arg(long)]
    pub manifest: Option<PathBuf>,
}

pub fn inspect(a: InspectArgs) -> Result<()> {
    let bytes = crate::util::read_input(&a.database)?;
    let db = PvsDatabase::decode(&bytes, &a.database)?;
    if let Some(m) = &a.manifest {
        let scene = crate::scene::load_scene(m)?;
        PvsDatabase::read(&a.database, scene.content_hash())?.validate_for(&scene, &a.database)?;
        outln!("matches {} ({})", m.display(), scene.content_hash());
    }
    let h = &db.header;
    outln!(
        "{}: {} bytes, scene {} (hash {}), source {}",
        a.database.display(),
        bytes.len(),
        h.scene,
        h.scene_hash,
        h.source
    );
    outln!("params {}", serde_json::to_string(&h.params).unwrap_or_default());
    match h.ids {
        crate::pvs::SetIds::Polygons => outln!("sets of polygon ids and mirror-cell ids"),
        crate::pvs::SetIds::Clusters { clusters, triangles } => {
            outln!("sets of draw clusters ({clusters} clusters of at most {triangles} triangles)")
        }
    }
    let f = db.set_figures();
    outln!("F and G: {} sets, {} ids in {} runs; {} bytes as roaring bitmaps", f.sets, f.ids, f.runs, f.roaring_bytes);
    outln!("cell  samples  renders  |union|  largest patch  empty patches  beams");
    for (i, c) in db.cells.iter().enumerate() {
        let largest = c.patches.iter().map(|p| p.len()).max().unwrap_or(0);
        let empty = c.patches.iter().filter(|p| p.is_empty()).count();
        let beams = c.beams.iter().fold(roaring::RoaringBitmap::new(), |a, b| a | b).len();
        outln!(
            "{i:>4}  {:>7}  {:>7}  {:>7}  {largest:>13}  {empty:>13}  {beams:>5}",
            c.samples,
            c.renders,
            c.union().len()
        );
    }
    outln!("mirror  baked  renders  non-empty sets  largest set");
    for (m, g) in db.mirrors.iter().enumerate() {
        let renders: u32 = g.samples.iter().sum();
        let nonempty = g.sets.iter().filter(|s| !s.is_empty()).count();
        let largest = g.sets.iter().map(|s| s.len()).max().unwrap_or(0);
        outln!("{m:>6}  {:>5}  {renders:>7}  {nonempty:>14}  {largest:>11}", g.baked);
    }
    Ok(())
}

/// `on` / `off` for a switch flag.
fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("'{s}': expected on or off")),
    }
}
