//! On-disk cache of the diffuse component, keyed by the scene's content hash and the shading
//! parameters; a second run skips the precompute. Corrupt or stale entries are recomputed.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{Error, Result};
use crate::util::{write_atomic, ContentHasher};

const MAGIC: &[u8; 8] = b"MVDIFF01";

/// Where caches live: `$MIRRORVIS_CACHE_DIR`, else `$XDG_CACHE_HOME/mirrorvis`, else
/// `~/.cache/mirrorvis`, else `./.mirrorvis-cache`.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("MIRRORVIS_CACHE_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("mirrorvis");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache").join("mirrorvis");
    }
    PathBuf::from(".mirrorvis-cache")
}

/// The cache key of a scene's diffuse component.
pub fn diffuse_key(scene_hash: &str, vertex_count: usize) -> String {
    let mut h = ContentHasher::default();
    // v2: shading-mesh boundary vertices moved to their edge's own points (issue 13's cracks);
    // the vertex count did not change, so without the version a v1 entry would be served.
    // v3: T-junction filler vertices appended to their host polygon's (issue 22's crack).
    h.str("diffuse-v4").str(scene_hash).u32s(&[vertex_count as u32]);
    h.finish_hex()
}

pub fn cache_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("diffuse-{key}.bin"))
}

/// Reads a cached entry; `Ok(None)` if absent, an error if present but unreadable or corrupt.
pub fn read(path: &Path, key: &str, vertex_count: usize) -> Result<Option<Vec<Vec3>>> {
    // Through the checked reader: a FIFO or device placed as an entry is refused, not hung on.
    let Some(bytes) = crate::util::read_optional(path)? else { return Ok(None) };
    let corrupt = |m: &str| Error::Cache { path: path.to_path_buf(), message: m.to_string() };
    let header = 8 + 32 + 8;
    if bytes.len() < header + 16 || &bytes[..8] != MAGIC {
        return Err(corrupt("not a mirrorvis diffuse cache (bad magic or truncated)"));
    }
    if &bytes[8..40] != key.as_bytes() {
        return Err(corrupt("key mismatch (stale entry)"));
    }
    let n = u64::from_le_bytes(bytes[40..48].try_into().unwrap()) as usize;
    if n != vertex_count || bytes.len() != header + n * 12 + 16 {
        return Err(corrupt("vertex count or size mismatch"));
    }
    let body = &bytes[..header + n * 12];
    let stored = u128::from_le_bytes(bytes[header + n * 12..].try_into().unwrap());
    if xxhash_rust::xxh3::xxh3_128(body) != stored {
        return Err(corrupt("checksum mismatch"));
    }
    let vals = body[header..]
        .chunks_exact(12)
        .map(|c| {
            Vec3::new(
                f32::from_le_bytes(c[0..4].try_into().unwrap()),
                f32::from_le_bytes(c[4..8].try_into().unwrap()),
                f32::from_le_bytes(c[8..12].try_into().unwrap()),
            )
        })
        .collect();
    Ok(Some(vals))
}

pub fn write(path: &Path, key: &str, values: &[Vec3]) -> Result<()> {
    let mut bytes = Vec::with_capacity(48 + values.len() * 12 + 16);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(key.as_bytes());
    bytes.extend_from_slice(&(values.len() as u64).to_le_bytes());
    for v in values {
        for c in v.to_array() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    let sum = xxhash_rust::xxh3::xxh3_128(&bytes);
    bytes.extend_from_slice(&sum.to_le_bytes());
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_corruption_detection() {
        let dir = tempfile::tempdir().unwrap();
        let key = diffuse_key("abc", 3);
        let p = cache_path(dir.path(), &key);
        assert!(read(&p, &key, 3).unwrap().is_none());
        let vals = vec![Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, Vec3::splat(0.5)];
        write(&p, &key, &vals).unwrap();
        assert_eq!(read(&p, &key, 3).unwrap().unwrap(), vals);
        assert!(read(&p, &diffuse_key("abd", 3), 3).is_err());
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[50] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        let e = read(&p, &key, 3).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        std::fs::write(&p, &bytes[..20]).unwrap();
        assert!(read(&p, &key, 3).is_err());
    }
}
