//! Choosing the ID source, and bakes cached by scene content hash + parameters + source, so a
//! second `mirrorvis demo` (or `walk`, `table1`) skips the bake.

use std::path::{Path, PathBuf};

use super::database::PvsDatabase;
use super::id_source::{GpuIdSource, IdSource, RayIdSource};
use super::mirrors::MirrorLayout;
use super::params::BakeParams;
use super::run::{bake_with, write_database, BakeReport};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::util::ContentHasher;
use crate::world::World;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceChoice {
    /// GPU ID buffers (wgpu).
    Gpu,
    /// One ray per pixel centre (the tracer's BVH).
    Ray,
    /// `gpu` on a hardware adapter, `ray` on a CPU one (lavapipe/llvmpipe), where rays were
    /// measured 2.1× faster (benches/README.md).
    Auto,
}

/// Is this adapter a CPU implementation (Mesa's lavapipe or llvmpipe)?
pub fn is_cpu_adapter(ctx: &GpuContext) -> bool {
    ctx.report.device_type == "Cpu" || ctx.report.name.contains("llvmpipe") || ctx.report.name.contains("lavapipe")
}

/// The ID source for `choice`; `ctx` is used (and required) only where the GPU is chosen.
pub fn make_source<'w>(
    choice: SourceChoice,
    world: &'w World,
    layout: MirrorLayout,
    ctx: impl FnOnce() -> Result<GpuContext>,
) -> Result<Box<dyn IdSource + 'w>> {
    Ok(match choice {
        SourceChoice::Ray => Box::new(RayIdSource::new(world, layout)),
        SourceChoice::Gpu => Box::new(GpuIdSource::new(ctx()?, world, layout)?),
        SourceChoice::Auto => {
            let ctx = ctx()?;
            if is_cpu_adapter(&ctx) {
                Box::new(RayIdSource::new(world, layout))
            } else {
                Box::new(GpuIdSource::new(ctx, world, layout)?)
            }
        }
    })
}

pub struct CachedBake {
    pub db: PvsDatabase,
    pub path: PathBuf,
    /// The bake's report: fresh, or the sidecar of the cached file (if readable).
    pub report: Option<BakeReport>,
    pub from_cache: bool,
}

/// The database for `world` and `params`, from `cache_dir` if an intact one is there, else
/// baked (with `choice`) and stored.
pub fn cached_bake(
    world: &World,
    params: &BakeParams,
    choice: SourceChoice,
    cache_dir: &Path,
    progress: bool,
) -> Result<CachedBake> {
    params.validate()?;
    let scene = &world.scene;
    let key = ContentHasher::default()
        .str(scene.content_hash())
        .str(&serde_json::to_string(params).unwrap_or_default())
        .str(&format!("{choice:?}"))
        .finish_hex();
    let path = cache_dir.join("pvs").join(format!("{}-{}.pvs", scene.name, &key[..16]));
    if path.is_file() {
        match PvsDatabase::read(&path, scene.content_hash()) {
            Ok(db) => return Ok(CachedBake { db, report: BakeReport::read_sidecar(&path), path, from_cache: true }),
            Err(e) => log::warn!("cached bake unusable, baking again: {e}"),
        }
    }
    let (db, mut report) = bake_with(world, params, choice, progress)?;
    write_database(&path, &db, &mut report)?;
    Ok(CachedBake { db, path, report: Some(report), from_cache: false })
}
