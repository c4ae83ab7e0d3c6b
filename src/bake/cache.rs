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
    /// The bake's report: fresh, or the sidecar of the cached file.
    pub report: Option<BakeReport>,
    pub from_cache: bool,
    /// xxh3-128 of the database file's bytes: what results derived from it are keyed by.
    pub database_xxh3: String,
}

/// The cache key of a bake: the key version, the database format, the scene's content hash,
/// every parameter's bits and the source choice.
pub fn cache_key(scene_hash: &str, params: &BakeParams, choice: SourceChoice) -> String {
    let mut key = ContentHasher::default();
    key.str(CACHE_KEY_VERSION).u32s(&[crate::pvs::database::FORMAT_VERSION]).str(scene_hash);
    params.hash_into(&mut key);
    key.str(choice.name()).finish_hex()
}

fn params_hash(p: &BakeParams) -> String {
    let mut h = ContentHasher::default();
    p.hash_into(&mut h);
    h.finish_hex()
}

/// The database for `world` and `params`, from `cache_dir` if an intact one is there, else
/// baked (with `choice`) and stored.
///
/// Content-addressed and self-checking: an entry is served only if its sections' checksums
/// hold, its header names this scene hash and exactly these parameters (and the source asked
/// for, unless `auto`), and its report beside it carries this full key and the hash of these
/// very bytes. Anything else — a valid database of the same scene with other parameters placed
/// under this name, an edited or missing report — is baked again and replaced; a FIFO or
/// device there is refused by the checked reader (and re-baked), never hung on.
pub fn cached_bake(
    world: &World,
    params: &BakeParams,
    choice: SourceChoice,
    cache_dir: &Path,
    progress: bool,
) -> Result<CachedBake> {
    params.validate_budget(world.scene.mirrors.len())?;
    let scene = &world.scene;
    let key = cache_key(scene.content_hash(), params, choice);
    let path = cache_dir.join("pvs").join(format!("{}-{}.pvs", scene.name, &key[..16]));
    match serve(&path, &key, scene.content_hash(), params, choice) {
        Ok(Some(c)) => return Ok(c),
        Ok(None) => {}
        Err(e) => log::warn!("cached bake unusable, baking again: {e}"),
    }
    let (db, mut report) = bake_with(world, params, choice, progress)?;
    report.cache_key = key;
    let db = write_database(&path, db, scene, &mut report)?;
    let database_xxh3 = report.database_xxh3.clone();
    Ok(CachedBake { db, path, report: Some(report), from_cache: false, database_xxh3 })
}

/// The cached entry at `path` if it is the one `key` names, intact; `Ok(None)` if absent.
fn serve(
    path: &Path,
    key: &str,
    scene_hash: &str,
    params: &BakeParams,
    choice: SourceChoice,
) -> Result<Option<CachedBake>> {
    let Some(bytes) = crate::util::read_optional(path)? else { return Ok(None) };
    let bad = |m: String| crate::Error::Cache { path: path.to_path_buf(), message: m };
    let db = PvsDatabase::decode(&bytes, path)?;
    if db.header.scene_hash != scene_hash {
        return Err(bad(format!("baked for scene hash {}, not {scene_hash}", db.header.scene_hash)));
    }
    if params_hash(&db.header.params) != params_hash(params) {
        return Err(bad("baked with other parameters than the ones asked for".into()));
    }
    if choice != SourceChoice::Auto && db.header.source.to_string() != choice.name() {
        return Err(bad(format!("baked with the {} source, not {choice}", db.header.source)));
    }
    let report = BakeReport::read_sidecar(path, &bytes)?
        .ok_or_else(|| bad("no report of these bytes beside it (missing, edited or another bake's)".into()))?;
    if report.cache_key != key {
        return Err(bad("its report carries another cache key".into()));
    }
    let database_xxh3 = report.database_xxh3.clone();
    Ok(Some(CachedBake { db, report: Some(report), path: path.to_path_buf(), from_cache: true, database_xxh3 }))
}
