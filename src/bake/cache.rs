//! Choosing the ID source, and bakes cached by scene content hash + parameters + source, so a
//! second `mirrorvis demo` (or `walk`, `table1`) skips the bake.

use std::path::{Path, PathBuf};

use super::run::{bake_with, write_database, BakeReport};
use super::source::SourceChoice;
use crate::error::Result;
use crate::pvs::{BakeParams, PvsDatabase};
use crate::util::{ContentHasher, Named};
use crate::world::World;

/// Changes whenever what a cached bake computes changes without the parameters changing.
const CACHE_KEY_VERSION: &str = "bake-cache-v2";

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
    params.validate_budget(world.scene.mirrors.len())?;
    let scene = &world.scene;
    let mut key = ContentHasher::default();
    key.str(CACHE_KEY_VERSION).u32s(&[crate::pvs::database::FORMAT_VERSION]).str(scene.content_hash());
    params.hash_into(&mut key);
    let key = key.str(choice.name()).finish_hex();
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
