//! The PVS database file: one per bake, depending only on the scene and the bake parameters
//! (timings go to the `FILE.json` report beside it), so the same seed gives the same bytes.
//!
//! Layout (little endian): magic `MIRRORVS`, format version (u32), then four sections, each
//! `tag (u32) · length (u64) · payload · xxh3-128 of the payload (u128)`:
//! - `HEAD`: JSON [`DatabaseHeader`]: scene name and content hash, every bake parameter, the view
//!   region, the ID source and the renders made;
//! - `FMAP` (map F): cell count (u32), then per cell `samples u32 · renders u32` and per face
//!   patch a set of polygon ids and mirror-cell ids;
//! - `BEAM`: per cell, per patch a set of incident-beam codes (none for a scene without
//!   mirrors);
//! - `GMAP` (map G): mirror count (u32), then per mirror a baked flag (u8), the sample count
//!   per back patch, and per (back patch, mirror cell) the reflected set.
//!
//! A set is a length-prefixed serialized roaring bitmap: PVS sets are sets of small integers
//! with long runs (ids are file order, and neighbouring polygons are seen together); roaring
//! compresses runs and sparse sets alike, unions fast at runtime and has a stable, documented
//! serialization. Written atomically. Loading checks the magic, the version, every checksum,
//! every count against the header; [`PvsDatabase::validate_for`] checks every code against the
//! scene, and [`PvsDatabase::read`] the scene hash: a truncated, corrupted, stale or foreign file
//! is an error, never a wrong PVS.

use std::path::Path;

use roaring::RoaringBitmap;
use serde::{Deserialize, Serialize};

use super::cells::CellGrid;
use super::params::BakeParams;
use super::sets::CellPvs;
use super::sets::MirrorPvs;
use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::util::write_atomic;

pub const MAGIC: &[u8; 8] = b"MIRRORVS";
pub const FORMAT_VERSION: u32 = 1;
const TAG_HEAD: u32 = u32::from_le_bytes(*b"HEAD");
const TAG_FMAP: u32 = u32::from_le_bytes(*b"FMAP");
const TAG_BEAM: u32 = u32::from_le_bytes(*b"BEAM");
const TAG_GMAP: u32 = u32::from_le_bytes(*b"GMAP");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatabaseHeader {
    pub scene: String,
    pub scene_hash: String,
    pub params: BakeParams,
    pub region: Aabb,
    /// Which ID source baked it (`gpu` or `ray`). Timings live in the JSON sidecar, not here,
    /// so the same inputs give the same file byte for byte.
    pub source: super::params::SourceName,
    pub renders: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PvsDatabase {
    pub header: DatabaseHeader,
    pub cells: Vec<CellPvs>,
    /// Map G, one entry per scene mirror (unbaked for mirrors no cell sees).
    pub mirrors: Vec<MirrorPvs>,
}

impl PvsDatabase {
    pub fn grid(&self) -> CellGrid {
        CellGrid::new(self.header.region, self.header.params.cells)
    }

    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        let head = serde_json::to_vec(&self.header).expect("header serializes");
        section(&mut out, TAG_HEAD, &head);
        let mut f = Vec::new();
        f.extend_from_slice(&(self.cells.len() as u32).to_le_bytes());
        for c in &self.cells {
            f.extend_from_slice(&c.samples.to_le_bytes());
            f.extend_from_slice(&c.renders.to_le_bytes());
            put_sets(&mut f, &c.patches);
        }
        section(&mut out, TAG_FMAP, &f);
        let mut b = Vec::new();
        for c in &self.cells {
            put_sets(&mut b, &c.beams);
        }
        section(&mut out, TAG_BEAM, &b);
        let mut g = Vec::new();
        g.extend_from_slice(&(self.mirrors.len() as u32).to_le_bytes());
        for m in &self.mirrors {
            g.push(m.baked as u8);
            g.extend_from_slice(&(m.samples.len() as u32).to_le_bytes());
            for s in &m.samples {
                g.extend_from_slice(&s.to_le_bytes());
            }
            put_sets(&mut g, &m.sets);
        }
        section(&mut out, TAG_GMAP, &g);
        out
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.encode())
    }

    /// Decodes and validates a database; `path` only names the file in errors.
    pub fn decode(bytes: &[u8], path: &Path) -> Result<PvsDatabase> {
        let err = |m: String| Error::Cache { path: path.to_path_buf(), message: m };
        let mut r = Reader { bytes, pos: 0 };
        let magic = r.take(8).map_err(|_| err("truncated: no header (not a mirrorvis PVS database?)".into()))?;
        if magic != MAGIC {
            return Err(err("bad magic: not a mirrorvis PVS database".into()));
        }
        let version = r.u32().map_err(|_| err("truncated in the header".into()))?;
        if version != FORMAT_VERSION {
            return Err(err(format!("format version {version}, this build reads version {FORMAT_VERSION}: re-bake")));
        }
        let head = r.section(TAG_HEAD, "HEAD").map_err(err)?;
        let header: DatabaseHeader = serde_json::from_slice(head).map_err(|e| err(format!("section HEAD: {e}")))?;
        header.params.validate().map_err(|e| err(format!("section HEAD: {e}")))?;
        let region = &header.region;
        if !(region.min.is_finite() && region.max.is_finite() && (region.max - region.min).min_element() > 0.0) {
            return Err(err(format!("section HEAD: view region {region:?} is not a finite box with volume")));
        }
        let fmap = r.section(TAG_FMAP, "FMAP").map_err(err)?;
        let mut f = Reader { bytes: fmap, pos: 0 };
        let fe = |m: &str| err(format!("section FMAP: {m}"));
        let n = f.u32().map_err(|_| fe("truncated"))? as usize;
        let expected_cells =
            (header.params.cells[0] as u64 * header.params.cells[1] as u64 * header.params.cells[2] as u64) as usize;
        if n != expected_cells {
            return Err(fe(&format!("{n} cells, the header's grid has {expected_cells}")));
        }
        let mut cells = Vec::with_capacity(n.min(1 << 20));
        for c in 0..n {
            let samples = f.u32().map_err(|_| fe("truncated"))?;
            let renders = f.u32().map_err(|_| fe("truncated"))?;
            let patches =
                get_sets(&mut f, Some(header.params.patches_per_cell())).map_err(|m| fe(&format!("cell {c}: {m}")))?;
            cells.push(CellPvs { samples, renders, patches, beams: Vec::new() });
        }
        if f.pos != fmap.len() {
            return Err(fe("trailing bytes"));
        }
        let beam = r.section(TAG_BEAM, "BEAM").map_err(err)?;
        let mut b = Reader { bytes: beam, pos: 0 };
        for (c, cell) in cells.iter_mut().enumerate() {
            cell.beams = get_sets(&mut b, None).map_err(|m| err(format!("section BEAM: cell {c}: {m}")))?;
            if !cell.beams.is_empty() && cell.beams.len() != cell.patches.len() {
                return Err(err(format!(
                    "section BEAM: cell {c} has {} beam lists for {} patches",
                    cell.beams.len(),
                    cell.patches.len()
                )));
            }
        }
        if b.pos != beam.len() {
            return Err(err("section BEAM: trailing bytes".into()));
        }
        let gmap = r.section(TAG_GMAP, "GMAP").map_err(err)?;
        let mut g = Reader { bytes: gmap, pos: 0 };
        let ge = |m: String| err(format!("section GMAP: {m}"));
        let n = g.u32().map_err(|_| ge("truncated".into()))? as usize;
        if n > gmap.len() {
            return Err(ge(format!("{n} mirrors cannot fit")));
        }
        let mut mirrors = Vec::with_capacity(n);
        for m in 0..n {
            let baked = match g.take(1).map_err(|_| ge("truncated".into()))?[0] {
                0 => false,
                1 => true,
                b => return Err(ge(format!("mirror {m}: bad flag {b}"))),
            };
            let ns = g.u32().map_err(|_| ge("truncated".into()))? as usize;
            if ns > gmap.len() {
                return Err(ge(format!("mirror {m}: {ns} sample counts cannot fit")));
            }
            let samples = (0..ns)
                .map(|_| g.u32())
                .collect::<std::result::Result<Vec<_>, _>>()
                .map_err(|_| ge("truncated".into()))?;
            let sets = get_sets(&mut g, None).map_err(|e| ge(format!("mirror {m}: {e}")))?;
            let want = (5 * header.params.patch_grid * header.params.patch_grid) as usize;
            if baked
                && (samples.len() != want
                    || sets.len() != want * (header.params.mirror_grid * header.params.mirror_grid) as usize)
            {
                return Err(ge(format!(
                    "mirror {m}: {} patches and {} sets do not match the parameters",
                    samples.len(),
                    sets.len()
                )));
            }
            mirrors.push(MirrorPvs { baked, samples, sets });
        }
        if g.pos != gmap.len() {
            return Err(ge("trailing bytes".into()));
        }
        if r.pos != bytes.len() {
            return Err(err("trailing bytes after the last section".into()));
        }
        Ok(PvsDatabase { header, cells, mirrors })
    }

    /// Checks that every count and code means something in `scene`: one G entry per mirror,
    /// the scene's view region, F sets of polygon or mirror-cell ids only, beam codes of
    /// existing mirror cells and half-box patches, G sets of existing ids. A file whose
    /// checksums hold but whose contents do not fit the scene is an error naming the section.
    pub fn validate_for(&self, scene: &crate::scene::Scene, path: &Path) -> Result<()> {
        let err = |m: String| Err(Error::Cache { path: path.to_path_buf(), message: m });
        let p = &self.header.params;
        if self.mirrors.len() != scene.mirrors.len() {
            return err(format!(
                "section GMAP: {} mirrors, scene '{}' has {}",
                self.mirrors.len(),
                scene.name,
                scene.mirrors.len()
            ));
        }
        if self.header.region != scene.view_region {
            return err(format!(
                "section HEAD: view region {:?}, scene '{}' has {:?}: re-bake",
                self.header.region, scene.name, scene.view_region
            ));
        }
        let layout = super::MirrorLayout::new(scene, p.mirror_grid, p.patch_grid);
        // Ids a set may hold: polygons 1..=n, then every mirror cell (u64: no wrap-around).
        let id_end = layout.base_id as u64 + layout.mirrors as u64 * layout.cells_per_mirror() as u64;
        let beam_end = layout.mirrors as u64 * layout.cells_per_mirror() as u64 * layout.patches_per_half_box() as u64;
        let out_of = |set: &RoaringBitmap, end: u64| set.min() == Some(0) || set.max().is_some_and(|m| m as u64 >= end);
        for (c, cell) in self.cells.iter().enumerate() {
            if let Some(k) = cell.patches.iter().position(|s| out_of(s, id_end)) {
                return err(format!("section FMAP: cell {c} patch {k} holds an id outside 1..{id_end}"));
            }
            if scene.mirrors.is_empty() && !cell.beams.is_empty() {
                return err(format!("section BEAM: cell {c} has beams, scene '{}' has no mirrors", scene.name));
            }
            if let Some(k) = cell.beams.iter().position(|s| s.max().is_some_and(|m| m as u64 >= beam_end)) {
                return err(format!("section BEAM: cell {c} patch {k} holds a beam code outside 0..{beam_end}"));
            }
            if !cell.is_baked() && (cell.patches.iter().any(|s| !s.is_empty()) || cell.renders > 0) {
                return err(format!("section FMAP: cell {c} has no samples but holds sets or renders"));
            }
            // Counts a bake cannot have produced: more eye points than the maximum, or more
            // face renders than six per eye point.
            if cell.samples > p.max_samples || cell.renders as u64 > 6 * cell.samples as u64 {
                return err(format!(
                    "section FMAP: cell {c} has {} samples and {} renders (max_samples {}, six renders per sample)",
                    cell.samples, cell.renders, p.max_samples
                ));
            }
        }
        for (m, g) in self.mirrors.iter().enumerate() {
            if !g.baked && (!g.sets.is_empty() || !g.samples.is_empty()) {
                return err(format!("section GMAP: mirror {m} is marked unbaked but holds sets"));
            }
            if let Some(k) = g.samples.iter().position(|&s| s > p.mirror_max_samples()) {
                return err(format!(
                    "section GMAP: mirror {m} back patch {k} has {} samples (at most {})",
                    g.samples[k],
                    p.mirror_max_samples()
                ));
            }
            if let Some(k) = g.sets.iter().position(|s| out_of(s, id_end)) {
                return err(format!("section GMAP: mirror {m} set {k} holds an id outside 1..{id_end}"));
            }
        }
        Ok(())
    }

    /// Reads `path` and checks that it was baked from the scene with `scene_hash`.
    pub fn read(path: &Path, scene_hash: &str) -> Result<PvsDatabase> {
        let bytes = crate::util::read_input(path)?;
        let db = PvsDatabase::decode(&bytes, path)?;
        if db.header.scene_hash != scene_hash {
            return Err(Error::Cache {
                path: path.to_path_buf(),
                message: format!(
                    "stale: baked for scene hash {}, the manifest now hashes to {scene_hash}: re-bake",
                    db.header.scene_hash
                ),
            });
        }
        Ok(db)
    }
}

/// A count, then length-prefixed serialized roaring bitmaps.
fn put_sets(out: &mut Vec<u8>, sets: &[RoaringBitmap]) {
    out.extend_from_slice(&(sets.len() as u32).to_le_bytes());
    for p in sets {
        let mut b = Vec::with_capacity(p.serialized_size());
        p.serialize_into(&mut b).expect("writing to a Vec cannot fail");
        out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        out.extend_from_slice(&b);
    }
}

fn get_sets(r: &mut Reader, expected: Option<usize>) -> std::result::Result<Vec<RoaringBitmap>, String> {
    let n = r.u32().map_err(|_| "truncated".to_string())? as usize;
    if let Some(e) = expected {
        if n != e {
            return Err(format!("{n} sets, expected {e}"));
        }
    }
    if n > r.bytes.len() {
        return Err(format!("{n} sets cannot fit in the section"));
    }
    let mut sets = Vec::with_capacity(n);
    for p in 0..n {
        let len = r.u32().map_err(|_| "truncated".to_string())? as usize;
        let b = r.take(len).map_err(|_| "truncated".to_string())?;
        sets.push(RoaringBitmap::deserialize_from(b).map_err(|e| format!("set {p}: {e}"))?);
    }
    Ok(sets)
}

fn section(out: &mut Vec<u8>, tag: u32, payload: &[u8]) {
    out.extend_from_slice(&tag.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&xxhash_rust::xxh3::xxh3_128(payload).to_le_bytes());
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> std::result::Result<&'a [u8], ()> {
        let end = self.pos.checked_add(n).ok_or(())?;
        let s = self.bytes.get(self.pos..end).ok_or(())?;
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self) -> std::result::Result<u32, ()> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn section(&mut self, tag: u32, name: &str) -> std::result::Result<&'a [u8], String> {
        let t = self.u32().map_err(|_| format!("truncated before section {name}"))?;
        if t != tag {
            return Err(format!("expected section {name}, found tag {t:#010x}"));
        }
        let len = self.take(8).map_err(|_| format!("section {name}: truncated length"))?;
        let len = u64::from_le_bytes(len.try_into().unwrap());
        let len = usize::try_from(len).map_err(|_| format!("section {name}: absurd length"))?;
        let payload = self.take(len).map_err(|_| format!("section {name}: truncated ({len} bytes announced)"))?;
        let sum = self.take(16).map_err(|_| format!("section {name}: truncated checksum"))?;
        if xxhash_rust::xxh3::xxh3_128(payload).to_le_bytes() != sum {
            return Err(format!("section {name}: checksum mismatch (corrupted)"));
        }
        Ok(payload)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn db(sets: Vec<Vec<u32>>, cells: u32) -> PvsDatabase {
        let params = BakeParams {
            face_res: 4,
            min_samples: 1,
            max_samples: 2,
            stop_after: 1,
            stop_growth: 0.0,
            seed: 9,
            ..BakeParams::preset(crate::pvs::Preset::Paper, [cells, 1, 1], 1, 10, 5)
        };
        let header = DatabaseHeader {
            scene: "t".into(),
            scene_hash: "abc".into(),
            params,
            region: Aabb::new(glam::Vec3::ZERO, glam::Vec3::ONE),
            source: crate::pvs::SourceName::Ray,
            renders: 12,
        };
        let cells = (0..cells as usize)
            .map(|c| {
                let patches: Vec<RoaringBitmap> = (0..6)
                    .map(|p| {
                        sets.get((c * 6 + p) % sets.len().max(1))
                            .map(|v| v.iter().copied().collect())
                            .unwrap_or_default()
                    })
                    .collect();
                let beams = if c % 2 == 0 { patches.iter().rev().cloned().collect() } else { Vec::new() };
                CellPvs { samples: c as u32, renders: 6 * c as u32, patches, beams }
            })
            .collect();
        let params = header.params;
        let per = (5 * params.patch_grid * params.patch_grid) as usize;
        let mirrors = vec![
            MirrorPvs::unbaked(),
            MirrorPvs {
                baked: true,
                samples: vec![3; per],
                sets: (0..per * 100)
                    .map(|k| if k % 7 == 0 { [k as u32 + 1].into_iter().collect() } else { RoaringBitmap::new() })
                    .collect(),
            },
        ];
        PvsDatabase { header, cells, mirrors }
    }

    proptest! {
        #[test]
        fn round_trip(sets in prop::collection::vec(prop::collection::vec(1u32..100_000, 0..50), 1..8), cells in 1u32..4) {
            let d = db(sets, cells);
            let back = PvsDatabase::decode(&d.encode(), Path::new("x.pvs")).unwrap();
            prop_assert_eq!(back, d);
        }

        #[test]
        fn any_single_byte_flip_or_truncation_is_an_error(at in 0usize..10_000, flip in 1u8..=255, cut in 0usize..10_000) {
            let bytes = db(vec![vec![1, 5, 9], vec![70_000]], 2).encode();
            let mut bad = bytes.clone();
            let at = at % bad.len();
            bad[at] ^= flip;
            prop_assert!(PvsDatabase::decode(&bad, Path::new("x.pvs")).is_err());
            let cut = cut % bytes.len();
            prop_assert!(PvsDatabase::decode(&bytes[..cut], Path::new("x.pvs")).is_err());
        }
    }

    #[test]
    fn stale_hash_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.pvs");
        db(vec![vec![1]], 1).write(&p).unwrap();
        assert!(PvsDatabase::read(&p, "abc").is_ok());
        let e = PvsDatabase::read(&p, "abd").unwrap_err().to_string();
        assert!(e.contains("stale") && e.contains("a.pvs"), "{e}");
    }
}
