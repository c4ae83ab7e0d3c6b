//! The PVS database file: one per bake, depending only on the scene and the bake parameters
//! (timings go to the `FILE.json` report beside it), so the same seed gives the same bytes.
//!
//! Layout (little endian): magic `MIRRORVS`, format version (u32), then four sections, each
//! `tag (u32) · length (u64) · payload · xxh3-128 of the payload (u128)`:
//! - `HEAD`: JSON [`DatabaseHeader`]: scene name and content hash, every bake parameter, the view
//!   region, the ID source, the renders made and the unit of the sets;
//! - `FMAP` (map F): cell count (u32), then per cell `samples u32 · renders u32` and per face
//!   patch a set (of draw clusters in what `bake` writes; of polygon ids and mirror-cell ids
//!   where the header says `polygons`, see [`SetIds`]);
//! - `BEAM`: per cell, per patch a set of incident-beam codes (none for a scene without
//!   mirrors);
//! - `GMAP` (map G): mirror count (u32), then per mirror a baked flag (u8), the sample count
//!   per back patch, and per (back patch, mirror cell) the reflected set (same unit as F).
//!
//! A set is stored as its runs of consecutive ids (varints, `put_sets`): PVS sets are sets of
//! small integers in runs (ids follow the file's order, and neighbouring polygons are seen
//! together); in memory it is a roaring bitmap, which unions fast at runtime. Written
//! atomically. Loading checks the magic, the version, every checksum,
//! every count against the header; [`PvsDatabase::validate_for`] checks every code against the
//! scene, and [`PvsDatabase::read`] the scene hash: a truncated, corrupted, stale or foreign file
//! is an error, never a wrong PVS.

use std::path::Path;

use roaring::RoaringBitmap;
use serde::{Deserialize, Serialize};

use super::cells::CellGrid;
use super::params::BakeParams;
use super::runs::runs_of;
use super::sets::CellPvs;
use super::sets::MirrorPvs;
use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::util::write_atomic;

pub const MAGIC: &[u8; 8] = b"MIRRORVS";
/// 2: sets in draw clusters ([`SetIds`]).
pub const FORMAT_VERSION: u32 = 2;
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
    /// What the F and G sets' integers are.
    pub ids: SetIds,
}

/// The unit of a database's F and G sets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "unit", rename_all = "snake_case")]
pub enum SetIds {
    /// Polygon ids (1..=n) and mirror-cell ids, as the bake samples them: the bake's own
    /// result in memory, before [`PvsDatabase::in_clusters`].
    #[default]
    Polygons,
    /// Clusters (0..`clusters`) of the scene's cluster table of at most `triangles` fan
    /// triangles each (`super::draw_sets`): what the walkthrough draws, and what `bake` writes.
    /// A build whose table differs (another scene, another cluster size) refuses the file.
    Clusters { clusters: u32, triangles: u32 },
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
        let mut ids_left = MAX_IDS_PER_FILE;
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
            let patches = get_sets(&mut f, Some(header.params.patches_per_cell()), &mut ids_left)
                .map_err(|m| fe(&format!("cell {c}: {m}")))?;
            cells.push(CellPvs { samples, renders, patches, beams: Vec::new() });
        }
        if f.pos != fmap.len() {
            return Err(fe("trailing bytes"));
        }
        let beam = r.section(TAG_BEAM, "BEAM").map_err(err)?;
        let mut b = Reader { bytes: beam, pos: 0 };
        for (c, cell) in cells.iter_mut().enumerate() {
            cell.beams =
                get_sets(&mut b, None, &mut ids_left).map_err(|m| err(format!("section BEAM: cell {c}: {m}")))?;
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
            let sets = get_sets(&mut g, None, &mut ids_left).map_err(|e| ge(format!("mirror {m}: {e}")))?;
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
        let (id_start, id_end) = match self.header.ids {
            SetIds::Polygons => (1, id_end),
            SetIds::Clusters { clusters, triangles } => {
                let table = scene.clusters().count();
                if triangles != crate::scene::CLUSTER_TRIANGLES || clusters as usize != table {
                    return err(format!(
                        "section HEAD: sets in {clusters} clusters of at most {triangles} triangles; this build cuts scene '{}' into {table} clusters of at most {}: re-bake",
                        scene.name,
                        crate::scene::CLUSTER_TRIANGLES
                    ));
                }
                (0, clusters as u64)
            }
        };
        let out_of = |set: &RoaringBitmap, end: u64| {
            set.min().is_some_and(|m| m < id_start) || set.max().is_some_and(|m| m as u64 >= end)
        };
        for (c, cell) in self.cells.iter().enumerate() {
            if let Some(k) = cell.patches.iter().position(|s| out_of(s, id_end)) {
                return err(format!("section FMAP: cell {c} patch {k} holds an id outside {id_start}..{id_end}"));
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
                return err(format!("section GMAP: mirror {m} set {k} holds an id outside {id_start}..{id_end}"));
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

/// The most ids one file may decode to: a run is a few bytes however long it is, so without a
/// cap a corrupt or hostile file of a few kilobytes could ask for gigabytes of bitmaps. 2^30 ids
/// take at most 128 MiB as bitmaps; the kitchen's database holds 22 million.
pub const MAX_IDS_PER_FILE: u64 = 1 << 30;

/// A count, then per set its runs of consecutive ids: the run count, then per run the gap from
/// the previous run's end (the first run: its start) and its length − 1, all LEB128 varints.
/// The sets are sets of cluster ids in runs (neighbouring clusters are seen together and ids
/// follow the file's order): on the kitchen, 4.0 million runs hold the F and G sets' 21.9
/// million ids, and the file takes 9.2 MB where roaring's serialization (no run containers in
/// the version used) would take 38 MB (`mirrorvis inspect DB` prints both).
fn put_sets(out: &mut Vec<u8>, sets: &[RoaringBitmap]) {
    out.extend_from_slice(&(sets.len() as u32).to_le_bytes());
    let mut runs: Vec<(u32, u32)> = Vec::new();
    for set in sets {
        runs.clear();
        runs.extend(runs_of(set));
        put_varint(out, runs.len() as u32);
        let mut next = 0u32;
        for &(start, end) in &runs {
            put_varint(out, start - next);
            put_varint(out, end - start);
            next = end.wrapping_add(1);
        }
    }
}

/// What a database's F and G sets hold, and what they take as stored and as roaring bitmaps
/// (`mirrorvis inspect`: the figures behind the file format's choice of runs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetFigures {
    pub sets: u64,
    pub ids: u64,
    pub runs: u64,
    /// What the same sets would take in roaring's own serialization.
    pub roaring_bytes: u64,
}

impl PvsDatabase {
    /// [`SetFigures`] over every F and G set (beams excluded).
    pub fn set_figures(&self) -> SetFigures {
        let f = self.cells.iter().flat_map(|c| c.patches.iter());
        let g = self.mirrors.iter().flat_map(|m| m.sets.iter());
        let mut figures = SetFigures::default();
        for set in f.chain(g) {
            figures.sets += 1;
            figures.ids += set.len();
            figures.runs += runs_of(set).count() as u64;
            figures.roaring_bytes += set.serialized_size() as u64;
        }
        figures
    }
}

/// Reads [`put_sets`]'s sets, counting the ids decoded against `ids_left` (the file's share of
/// [`MAX_IDS_PER_FILE`]).
fn get_sets(
    r: &mut Reader,
    expected: Option<usize>,
    ids_left: &mut u64,
) -> std::result::Result<Vec<RoaringBitmap>, String> {
    let n = r.u32().map_err(|_| "truncated".to_string())? as usize;
    if let Some(e) = expected {
        if n != e {
            return Err(format!("{n} sets, expected {e}"));
        }
    }
    // Every set takes one byte at least.
    if n > r.bytes.len() - r.pos {
        return Err(format!("{n} sets cannot fit in the section"));
    }
    let mut sets = Vec::with_capacity(n);
    for p in 0..n {
        let bad = |m: &str| format!("set {p}: {m}");
        let runs = r.varint().map_err(|_| bad("truncated"))?;
        // Every run takes two bytes at least.
        if runs as usize > (r.bytes.len() - r.pos) / 2 {
            return Err(bad(&format!("{runs} runs cannot fit in the section")));
        }
        let mut set = RoaringBitmap::new();
        let mut next = 0u64;
        for k in 0..runs {
            let gap = r.varint().map_err(|_| bad("truncated"))? as u64;
            let length = r.varint().map_err(|_| bad("truncated"))? as u64 + 1;
            if k > 0 && gap == 0 {
                return Err(bad(&format!("run {k} touches the one before (not written by mirrorvis)")));
            }
            let (start, end) = (next + gap, next + gap + length - 1);
            if end > u32::MAX as u64 {
                return Err(bad(&format!("run {k} ends past 2^32 − 1")));
            }
            *ids_left = ids_left.checked_sub(length).ok_or_else(|| {
                bad(&format!("the file holds more than {MAX_IDS_PER_FILE} ids (corrupt or hostile runs)"))
            })?;
            set.insert_range(start as u32..=end as u32);
            next = end + 1;
        }
        sets.push(set);
    }
    Ok(sets)
}

fn put_varint(out: &mut Vec<u8>, mut v: u32) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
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
    /// A LEB128 varint of at most five bytes that fits a u32.
    fn varint(&mut self) -> std::result::Result<u32, ()> {
        let mut v = 0u64;
        for k in 0..5 {
            let b = self.take(1)?[0];
            v |= ((b & 0x7f) as u64) << (7 * k);
            if b & 0x80 == 0 {
                return u32::try_from(v).map_err(|_| ());
            }
        }
        Err(())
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
            ids: crate::pvs::SetIds::Polygons,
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
    fn sets_round_trip_as_runs_including_the_extreme_ids() {
        let sets: Vec<RoaringBitmap> = vec![
            RoaringBitmap::new(),
            [0u32].into_iter().collect(),
            [u32::MAX].into_iter().collect(),
            (0..70_000).chain(70_002..70_003).chain([u32::MAX - 1, u32::MAX]).collect(),
            (5..9).chain(11..12).chain(1 << 20..(1 << 20) + 3).collect(),
        ];
        let mut out = Vec::new();
        put_sets(&mut out, &sets);
        // The run encoding: 4 runs of `sets[3]` take a few bytes, not 70,000 ids' worth.
        assert!(out.len() < 4 + 5 * 11, "{} bytes", out.len());
        let mut ids = MAX_IDS_PER_FILE;
        let back = get_sets(&mut Reader { bytes: &out, pos: 0 }, Some(sets.len()), &mut ids).unwrap();
        assert_eq!(back, sets);
        assert_eq!(MAX_IDS_PER_FILE - ids, sets.iter().map(|s| s.len()).sum::<u64>());
    }

    #[test]
    fn set_figures_count_maximal_runs() {
        let mut d = db(vec![vec![]], 1);
        d.cells[0].patches = [vec![1u32, 2, 3, 8], vec![], vec![70_000]].map(|v| v.into_iter().collect()).to_vec();
        d.mirrors[1].sets = vec![[4u32, 5].into_iter().collect()];
        let f = d.set_figures();
        assert_eq!((f.sets, f.ids, f.runs), (4, 7, 4));
        let roaring: usize = d.cells[0].patches.iter().chain(&d.mirrors[1].sets).map(|s| s.serialized_size()).sum();
        assert_eq!(f.roaring_bytes, roaring as u64);
    }

    #[test]
    fn runs_past_the_id_cap_or_touching_or_past_u32_are_refused_before_allocating() {
        let read = |body: &[u8], cap: u64| {
            let bytes = [&1u32.to_le_bytes()[..], body].concat();
            let mut ids = cap;
            get_sets(&mut Reader { bytes: &bytes, pos: 0 }, None, &mut ids).map(|_| ids)
        };
        // One run of 2^32 - 1 ids: seven bytes.
        let huge = [1, 0, 0xfe, 0xff, 0xff, 0xff, 0x0f];
        assert!(read(&huge, MAX_IDS_PER_FILE).unwrap_err().contains("more than"));
        // The cap is the whole file's: ten ids against a cap of nine.
        assert!(read(&[1, 0, 9], 9).unwrap_err().contains("more than"));
        assert_eq!(read(&[1, 0, 9], 10).unwrap(), 0);
        assert!(read(&[2, 0, 0, 0, 0], 10).unwrap_err().contains("touches"));
        assert!(read(&[2, 0, 0, 0xfe, 0xff, 0xff, 0xff, 0x0f, 3], 10).unwrap_err().contains("past 2^32"));
        // A varint of six bytes, or one past u32, is not a count.
        assert!(read(&[0xff, 0xff, 0xff, 0xff, 0xff, 0x01], 10).unwrap_err().contains("truncated"));
        assert!(read(&[0x80, 0x80, 0x80, 0x80, 0x10], 10).is_err());
        assert!(read(&[200, 1], 10).unwrap_err().contains("cannot fit"));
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
