//! Choosing the ID source, and bakes cached by scene content hash + parameters + source, so a
//! second `mirrorvis demo` (or `walk`, `table1`) skips the bake.

use std::path::{Path, PathBuf};

use super::database::PvsDatabase;
use super::id_source::{GpuIdSource, IdSource, RayIdSource};
use super::mirrors::MirrorLayout;
use super::params::BakeParams;
use super::run::{bake, BakeReport};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::output::write_json;
use crate::util::{write_atomic, ContentHasher};
use crate::world::World;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceChoice {
    /// GPU ID buffers (wgpu).
    Gpu,
    /// One ray per pixel centre (the tracer's BVH).
    Ray,
    /// `gpu` on a hardware adapter, `ray` on a CPU one (lavapipe/llvmpipe), where rays were
    /// measured 4.8× faster (benches/README.md).
    Auto,
}

/// Is this adapter a CPU implementation (Mesa's lavapipe or llvmpipe)?
pub fn is_cpu_adapter(ctx: &GpuContext) -> bool {
    ctx.report.device_type == "Cpu" || ctx.report.name.contains("llvmpipe") || ctx.report.name.contains("lavapipe")
}

/// The ID source for `choice`; `ctx` is used (and required) only where the GPU is chosen.
pub fn make_source<'w>(choice: SourceChoice, world: &'w World, layout: MirrorLayout, ctx: impl FnOnce() -> Result<GpuContext>) -> Result<Box<dyn IdSource + 'w>> {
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
    /// The bake's report: fresh, or the sidecar of the cached file.
    pub report: Option<serde_json::Value>,
    pub from_cache: bool,
}

/// The database for `world` and `params`, from `cache_dir` if an intact one is there, else
/// baked (with `choice`) and stored.
pub fn cached_bake(world: &World, params: &BakeParams, choice: SourceChoice, cache_dir: &Path, progress: bool) -> Result<CachedBake> {
    params.validate()?;
    let scene = &world.scene;
    let key = ContentHasher::default().str(scene.content_hash()).str(&serde_json::to_string(params).unwrap_or_default()).str(&format!("{choice:?}")).finish_hex();
    let path = cache_dir.join("pvs").join(format!("{}-{}.pvs", scene.name, &key[..16]));
    let sidecar = path.with_extension("pvs.json");
    if path.is_file() {
        match PvsDatabase::read(&path, scene.content_hash()) {
            Ok(db) => {
                let report = std::fs::read(&sidecar).ok().and_then(|b| serde_json::from_slice(&b).ok());
                return Ok(CachedBake { db, path, report, from_cache: true });
            }
            Err(e) => log::warn!("cached bake unusable, baking again: {e}"),
        }
    }
    let layout = MirrorLayout::new(scene, params.mirror_grid, params.patch_grid);
    let mut source = make_source(choice, world, layout, GpuContext::new)?;
    let (db, mut report): (PvsDatabase, BakeReport) = bake(world, params, source.as_mut(), progress)?;
    let bytes = db.encode();
    report.database_bytes = bytes.len();
    write_atomic(&path, &bytes)?;
    write_json(&sidecar, &report)?;
    Ok(CachedBake { db, path, report: serde_json::to_value(&report).ok(), from_cache: false })
}
