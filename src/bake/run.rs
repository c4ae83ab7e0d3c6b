//! A whole bake: every view cell's F, with a progress bar, per-stage timings and the database.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::direct::bake_cell;
use super::global::GlobalSets;
use super::source::IdSource;
use crate::error::Result;
use crate::pvs::cells::CellGrid;
use crate::pvs::database::{DatabaseHeader, PvsDatabase};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::params::BakeParams;
use crate::pvs::CellPvs;
use crate::world::World;

/// Work a bake left out, and why (the report lists each; `Display` says it in words).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Skipped {
    /// View cells whose centre lies in a manifest `bake.unwalkable` box.
    UnwalkableCells { cells: usize },
    /// View cells none of whose eye points is in free space.
    SolidCells { cells: usize },
    /// Eye points inside solid geometry, replaced by the next of the sequence.
    SolidEyePoints { eye_points: u64 },
    /// The free-space test cannot answer for this scene (no closed surface with a known inside).
    NoFreeSpaceTest,
    /// A scene without mirrors: no incident beams, no map G.
    NoMirrors,
    /// A mirror no cell sees: no map G for it.
    UnseenMirror { mirror: String },
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Skipped::UnwalkableCells { cells } => write!(f, "{cells} view cells marked unwalkable: not sampled"),
            Skipped::SolidCells { cells } => {
                write!(f, "{cells} view cells with no free space (inside solid geometry): not sampled")
            }
            Skipped::SolidEyePoints { eye_points } => {
                write!(f, "{eye_points} eye points inside solid geometry: not sampled")
            }
            Skipped::NoFreeSpaceTest => f.write_str(
                "free-space test not available (no closed surface with a known inside): every eye point sampled",
            ),
            Skipped::NoMirrors => f.write_str("no mirrors: no incident beams and no map G"),
            Skipped::UnseenMirror { mirror } => write!(f, "mirror '{mirror}' is seen from no cell: no map G for it"),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BakeReport {
    pub scene: String,
    pub source: crate::pvs::SourceName,
    pub params: BakeParams,
    pub cells: usize,
    pub samples: u64,
    pub renders: u64,
    pub direct_seconds: f64,
    pub mirror_seconds: f64,
    pub mirror_renders: u64,
    pub renders_per_second: f64,
    pub seconds_per_cell: f64,
    /// What the scene did not need (and was therefore not computed).
    pub skipped: Vec<Skipped>,
    /// Size of the encoded file; set by whoever encodes it ([`PvsDatabase::encode`] once).
    pub database_bytes: usize,
    /// xxh3-128 of the encoded file: binds this report to those bytes (database and report are
    /// two files; a reader uses a report only beside the database it describes).
    #[serde(default)]
    pub database_xxh3: String,
    /// Set by the bake cache only: the full key (scene hash, every parameter, source, format)
    /// the entry was baked for, checked before it is served.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub cache_key: String,
    pub distinct_polygons_in_pvs: u64,
    /// Distinct incident beams recorded over all cells.
    pub incident_beams: u64,
    /// Mirrors that some cell sees (the only ones map G will need).
    pub mirrors_seen: Vec<String>,
}

impl BakeReport {
    /// F and G together, in seconds.
    pub fn seconds(&self) -> f64 {
        self.direct_seconds + self.mirror_seconds
    }

    /// The report beside database `db` (`DB.json`), if it is there, readable, and the report
    /// of these very bytes (its `database_xxh3` is the hash of `db_bytes`): a sidecar left
    /// from another bake, or edited, is not used. Read through the checked reader: a FIFO or
    /// device there is an error, never a hang.
    pub fn read_sidecar(db: &std::path::Path, db_bytes: &[u8]) -> Result<Option<BakeReport>> {
        let path = sidecar_path(db);
        let Some(bytes) = crate::util::read_optional(&path)? else { return Ok(None) };
        let Ok(report) = serde_json::from_slice::<BakeReport>(&bytes) else {
            log::warn!("{}: not a bake report; ignored", path.display());
            return Ok(None);
        };
        if report.database_xxh3 != database_hash(db_bytes) {
            log::warn!("{}: the report of another database (its hash differs); ignored", path.display());
            return Ok(None);
        }
        if !report.seconds().is_finite() || report.seconds() < 0.0 {
            return Err(crate::Error::Manifest {
                path,
                message: format!(
                    "direct_seconds + mirror_seconds = {}: must be finite and non-negative",
                    report.seconds()
                ),
            });
        }
        Ok(Some(report))
    }
}

/// The content hash of an encoded database, as its report records it.
pub fn database_hash(bytes: &[u8]) -> String {
    format!("{:032x}", xxhash_rust::xxh3::xxh3_128(bytes))
}

/// Where a database's report goes: `FILE.json` beside `FILE`.
pub fn sidecar_path(db: &std::path::Path) -> std::path::PathBuf {
    let mut p = db.as_os_str().to_owned();
    p.push(".json");
    p.into()
}

/// Writes `db` in the draw clusters of `scene` (what the walkthrough reads, a fraction of the
/// polygon sets' size) and its report, with the encoded size and hash, atomically; returns the
/// database as written.
pub fn write_database(
    path: &std::path::Path,
    db: PvsDatabase,
    scene: &crate::scene::Scene,
    report: &mut BakeReport,
) -> Result<PvsDatabase> {
    let db = db.in_clusters(scene);
    let bytes = db.encode();
    report.database_bytes = bytes.len();
    report.database_xxh3 = database_hash(&bytes);
    crate::util::write_atomic(path, &bytes)?;
    crate::output::write_json(&sidecar_path(path), report)?;
    Ok(db)
}

/// [`bake`] with the ID source `choice` names (a GPU context is opened only if it is used).
pub fn bake_with(
    world: &World,
    params: &BakeParams,
    choice: super::source::SourceChoice,
    show_progress: bool,
) -> Result<(PvsDatabase, BakeReport)> {
    let layout = MirrorLayout::new(&world.scene, params.mirror_grid, params.patch_grid);
    let mut source = super::source::make_source(choice, world, layout, crate::gpu::GpuContext::new)?;
    bake(world, params, source.as_mut(), show_progress)
}

pub fn bake(
    world: &World,
    params: &BakeParams,
    source: &mut dyn IdSource,
    show_progress: bool,
) -> Result<(PvsDatabase, BakeReport)> {
    params.validate_budget(world.scene.mirrors.len())?;
    let scene = &world.scene;
    let grid = CellGrid::new(scene.view_region, params.cells);
    let layout = MirrorLayout::new(scene, params.mirror_grid, params.patch_grid);
    let bar = if show_progress { ProgressBar::new(grid.cell_count() as u64) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("bake F {bar:30} {pos}/{len} cells  {msg}  eta {eta}").unwrap());
    let start = Instant::now();
    let mut cells = Vec::with_capacity(grid.cell_count());
    let (mut samples, mut renders) = (0u64, 0u64);
    let (mut unwalkable, mut solid, mut rejected_eyes) = (0, 0, 0u64);
    let mut global =
        params.global_sampling.then(|| GlobalSets::new(grid.cell_count(), params, !scene.mirrors.is_empty()));
    for cell in 0..grid.cell_count() {
        // A skipped cell keeps zero samples and empty sets: the walkthrough falls back there.
        let centre = grid.cell_bounds(cell).center();
        let marked = scene.unwalkable.iter().any(|u| u.contains(centre));
        if marked {
            unwalkable += 1;
            cells.push(CellPvs::skipped(params, !scene.mirrors.is_empty()));
            bar.inc(1);
            continue;
        }
        let baked = bake_cell(source, world, &layout, &grid, cell, params, global.as_mut())?;
        if !baked.pvs.is_baked() {
            // No eye point outside solid geometry: the cell has no free space.
            solid += 1;
            cells.push(baked.pvs);
            bar.inc(1);
            continue;
        }
        rejected_eyes += baked.rejected_eyes as u64;
        let pvs = baked.pvs;
        samples += pvs.samples as u64;
        renders += pvs.renders as u64;
        cells.push(pvs);
        bar.set_message(format!(
            "{samples} samples, {:.0} renders/s",
            renders as f64 / start.elapsed().as_secs_f64().max(1e-9)
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    // What other cells' rays saw joins each sampled cell's sets (skipped cells fall back at
    // run time and stay empty).
    if let Some(g) = global {
        for ((cell, patches), beams) in cells.iter_mut().zip(g.patches).zip(g.beams) {
            if cell.is_baked() {
                for (own, found) in cell.patches.iter_mut().zip(patches).chain(cell.beams.iter_mut().zip(beams)) {
                    *own |= found;
                }
            }
        }
    }
    let direct_seconds = start.elapsed().as_secs_f64();
    let mut skipped: Vec<Skipped> = Vec::new();
    if unwalkable > 0 {
        skipped.push(Skipped::UnwalkableCells { cells: unwalkable });
    }
    if solid > 0 {
        skipped.push(Skipped::SolidCells { cells: solid });
    }
    if rejected_eyes > 0 {
        skipped.push(Skipped::SolidEyePoints { eye_points: rejected_eyes });
    }
    if !crate::tracer::free_space_testable(world) {
        skipped.push(Skipped::NoFreeSpaceTest);
    }
    if scene.mirrors.is_empty() {
        skipped.push(Skipped::NoMirrors);
    }
    let union = cells.iter().fold(roaring::RoaringBitmap::new(), |a, c| a | c.union());
    let beams = cells.iter().flat_map(|c| c.beams.iter()).fold(roaring::RoaringBitmap::new(), |a, b| a | b);
    let mut seen = vec![false; scene.mirrors.len()];
    for code in &beams {
        seen[layout.decode_beam(code).0.mirror as usize] = true;
    }
    let g_start = Instant::now();
    let gbar = if show_progress {
        ProgressBar::new(seen.iter().filter(|s| **s).count() as u64)
    } else {
        ProgressBar::hidden()
    };
    gbar.set_style(ProgressStyle::with_template("bake G {bar:30} {pos}/{len} mirrors  {msg}  eta {eta}").unwrap());
    let mut mirrors = Vec::with_capacity(scene.mirrors.len());
    let mut mirror_renders = 0u64;
    let back_patches = seen.iter().filter(|s| **s).count() * layout.patches_per_half_box() as usize;
    let back_patch_samples = params.back_patch_max_samples(back_patches);
    for (m, s) in seen.iter().enumerate() {
        if !s {
            skipped.push(Skipped::UnseenMirror { mirror: scene.mirrors[m].name.clone() });
            mirrors.push(crate::pvs::MirrorPvs::unbaked());
            continue;
        }
        let g = super::reflected::bake_mirror(source, world, &layout, m as u32, params, back_patch_samples)?;
        mirror_renders += g.samples.iter().map(|&n| n as u64).sum::<u64>();
        mirrors.push(g);
        gbar.set_message(format!(
            "{mirror_renders} renders, {:.0} renders/s",
            mirror_renders as f64 / g_start.elapsed().as_secs_f64().max(1e-9)
        ));
        gbar.inc(1);
    }
    gbar.finish_and_clear();
    let mirror_seconds = g_start.elapsed().as_secs_f64();
    let db = PvsDatabase {
        header: DatabaseHeader {
            scene: scene.name.clone(),
            scene_hash: scene.content_hash().to_string(),
            params: *params,
            region: scene.view_region,
            source: source.name(),
            renders: renders + mirror_renders,
            ids: crate::pvs::SetIds::Polygons,
        },
        cells,
        mirrors,
    };
    let report = BakeReport {
        scene: scene.name.clone(),
        source: source.name(),
        params: *params,
        cells: grid.cell_count(),
        samples,
        renders,
        direct_seconds,
        mirror_seconds,
        mirror_renders,
        renders_per_second: (renders + mirror_renders) as f64 / (direct_seconds + mirror_seconds).max(1e-9),
        seconds_per_cell: direct_seconds / grid.cell_count() as f64,
        skipped,
        database_bytes: 0,
        database_xxh3: String::new(),
        cache_key: String::new(),
        distinct_polygons_in_pvs: union.iter().filter(|&id| id < layout.base_id).count() as u64,
        incident_beams: beams.len(),
        mirrors_seen: scene.mirrors.iter().zip(&seen).filter(|(_, s)| **s).map(|(m, _)| m.name.clone()).collect(),
    };
    Ok((db, report))
}
