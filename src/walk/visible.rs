//! The runtime PVS lookup (docs/METHOD.md §5, steps 1–2 and the reflected sets of step 4): the
//! eye's view cell, its face patches culled against the frustum by the per-face quadtrees, the
//! union of their F sets and incident beams, and per mirror with beams the reflected set
//! ∪ F_m[q, mirror(p')] — all in clusters of the scene's `ClusterTable`. The database stores
//! its sets in those clusters (`pvs::draw_sets`; a database in polygons, as a bake leaves it in
//! memory, is converted once at load), so a frame's work is in proportion to the patches kept
//! and the clusters they hold, never to polygons.

use std::time::Instant;

use rayon::prelude::*;
use roaring::{MultiOps, RoaringBitmap};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::{frustum_planes, Camera};
use crate::gpu::{SetUnit, VisibleSet};
use crate::ids::MirrorId;
use crate::pvs::cells::{CellGrid, FACES};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::quadtree::visible_patches;
use crate::pvs::runs::{DenseIds, SetRuns};
use crate::pvs::PvsDatabase;
use crate::scene::Scene;

/// What the PVS lookup found for one eye and frustum (the paper's Table 1 columns among them).
#[derive(Clone, Debug, Default, Serialize)]
pub struct PvsStats {
    pub cell: usize,
    pub patches_kept: u32,
    pub patches_total: u32,
    pub incident_beams: u32,
    /// Polygons of the direct set (mirror polygons included where one of their cells is seen),
    /// before frustum culling.
    pub polygons_direct: u64,
    /// Polygons of the reflected sets, summed over mirrors, before culling.
    pub polygons_reflected: u64,
    /// Clusters of the direct set and of the reflected sets (summed), before culling.
    pub clusters_direct: u64,
    pub clusters_reflected: u64,
    /// Mirrors with at least one incident beam (the only ones that get a reflection pass).
    pub mirrors_reflected: Vec<String>,
    pub cull_seconds: f64,
}

/// Why an overlay frame was drawn in frustum mode instead.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Fallback {
    /// The eye is in no view cell.
    OutsideRegion { eye: glam::Vec3 },
    /// The eye's cell was not sampled (unwalkable, or no free space).
    UnbakedCell { eye: glam::Vec3, cell: usize },
}

impl std::fmt::Display for Fallback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fallback::OutsideRegion { eye } => write!(f, "eye {eye} is outside the view region"),
            Fallback::UnbakedCell { eye, cell } => {
                write!(f, "eye {eye} is in view cell {cell}, which was not baked (unwalkable or no free space)")
            }
        }
    }
}

/// The lookup's answer: sets to draw, or why the frame must fall back to frustum culling.
#[derive(Clone, Debug)]
pub enum Lookup {
    Sets(VisibleSet, PvsStats),
    Fallback(Fallback),
}

/// Deliberate faults, for testing that verification catches them (never set in production).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Fault {
    /// Drop this share of the direct set's entries (deterministically, by id hash).
    DropEntries(f32),
    /// Read face patch k + 1 instead of k.
    ShiftPatch,
    /// Read G under the wrong back patch (p + 1 instead of mirror(p')).
    WrongMirrorPatch,
}

/// Clusters (ascending) and the polygons they hold.
#[derive(Clone, Debug, Default)]
struct ClusterList {
    ids: Vec<u32>,
    polygons: u64,
}

/// A loaded database ready for per-frame lookups.
pub struct PvsRuntime {
    /// The database, its sets in draw clusters.
    pub db: PvsDatabase,
    grid: CellGrid,
    layout: MirrorLayout,
    /// Per cell, per mirror: the union of the reflected cluster sets of every beam the cell's
    /// patches hold (`None`: no beam on that mirror).
    cell_reflected: Vec<Vec<Option<ClusterList>>>,
    /// Every F set as runs of clusters (cell c's patch k is set `cell_first[c] + k`): what a
    /// frame unions, word by word (`pvs::runs`).
    patch_runs: SetRuns,
    cell_first: Vec<usize>,
    /// Polygons per draw cluster (for the statistics, without touching a polygon per frame).
    cluster_sizes: Vec<u32>,
    /// Test-only fault injection (see [`Fault`]; set through `set_fault`, which re-derives
    /// what depends on it).
    fault: Option<Fault>,
}

impl PvsRuntime {
    /// `db` must have been baked for `scene` (the caller loaded it with the scene hash check).
    pub fn new(scene: &Scene, db: PvsDatabase) -> Result<PvsRuntime> {
        db.validate_for(scene, std::path::Path::new("the PVS database"))?;
        PvsRuntime::checked(scene, db)
    }

    fn checked(scene: &Scene, db: PvsDatabase) -> Result<PvsRuntime> {
        if db.mirrors.len() != scene.mirrors.len() {
            return Err(Error::Param {
                field: "pvs",
                message: format!(
                    "the PVS database has {} mirrors, the scene {}",
                    db.mirrors.len(),
                    scene.mirrors.len()
                ),
            });
        }
        let p = db.header.params;
        let layout = MirrorLayout::new(scene, p.mirror_grid, p.patch_grid);
        let table = scene.clusters();
        let db = db.in_clusters(scene);
        let cell_first =
            db.cells.iter().scan(0, |next, c| Some(std::mem::replace(next, *next + c.patches.len()))).collect();
        let mut runtime = PvsRuntime {
            grid: db.grid(),
            layout,
            cell_reflected: Vec::new(),
            patch_runs: SetRuns::of(db.cells.iter().flat_map(|c| &c.patches)),
            cell_first,
            cluster_sizes: (0..table.count() as u32).map(|k| table.members(k).len() as u32).collect(),
            db,
            fault: None,
        };
        runtime.cell_reflected =
            (0..runtime.db.cells.len()).into_par_iter().map(|c| runtime.reflected_of_cell(c)).collect();
        Ok(runtime)
    }

    /// Per mirror, the union of the reflected cluster sets of all beams of `cell`'s patches.
    fn reflected_of_cell(&self, cell: usize) -> Vec<Option<ClusterList>> {
        let beams = self.db.cells[cell].beams.iter().union();
        let mut sets: Vec<Vec<&RoaringBitmap>> = vec![Vec::new(); self.db.mirrors.len()];
        for code in &beams {
            let (c, front) = self.layout.decode_beam(code);
            if self.db.mirrors[c.mirror as usize].baked {
                sets[c.mirror as usize].push(self.mirror_set(c.mirror as usize, front, c.i, c.j));
            }
        }
        sets.into_iter().map(|s| (!s.is_empty()).then(|| self.listed(&s.union()))).collect()
    }

    /// `set`'s clusters as a list, with the polygons they hold: one pass over the bitmap
    /// (iterating a bitmap costs more per element than anything else a frame does with it).
    fn listed(&self, set: &RoaringBitmap) -> ClusterList {
        let mut ids = Vec::with_capacity(set.len() as usize);
        let mut polygons = 0;
        for k in set {
            ids.push(k);
            polygons += self.cluster_sizes[k as usize] as u64;
        }
        ClusterList { ids, polygons }
    }

    /// Injects `fault` (tests only): the sets derived at load are derived again through it.
    pub fn set_fault(&mut self, fault: Option<Fault>) {
        self.fault = fault;
        self.cell_reflected = (0..self.db.cells.len()).into_par_iter().map(|c| self.reflected_of_cell(c)).collect();
    }

    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// The index of the patch set the runtime reads for face patch `patch` of `cell`.
    fn patch_index(&self, cell: usize, patch: usize) -> usize {
        let n = self.db.cells[cell].patches.len();
        if self.fault == Some(Fault::ShiftPatch) {
            (patch + 1) % n
        } else {
            patch
        }
    }

    /// The front patch whose G sets the runtime reads for `front`.
    fn mirror_front(&self, front: u32) -> u32 {
        if self.fault == Some(Fault::WrongMirrorPatch) {
            (front + 1) % self.layout.patches_per_half_box()
        } else {
            front
        }
    }

    /// Reads the database at `path`, checking it against `scene` (magic, version, checksums,
    /// scene hash).
    pub fn load(scene: &Scene, path: &std::path::Path) -> Result<PvsRuntime> {
        let db = PvsDatabase::read(path, scene.content_hash())?;
        db.validate_for(scene, path)?;
        PvsRuntime::checked(scene, db)
    }

    /// Bytes the F sets' runs take beside the database (what the frame's union reads).
    pub fn patch_runs_bytes(&self) -> usize {
        self.patch_runs.heap_bytes()
    }

    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// F(V, M) of face patch `patch` of `cell` in draw clusters, as the runtime reads it.
    pub fn patch_set(&self, cell: usize, patch: usize) -> &RoaringBitmap {
        &self.db.cells[cell].patches[self.patch_index(cell, patch)]
    }

    /// G(B_in(q, p')) = F_m[q, mirror(p')] for mirror cell (i, j) of `mirror` and front patch
    /// `front` (back patch p is stored under its front twin's index), in draw clusters, as the
    /// runtime reads it.
    pub fn mirror_set(&self, mirror: usize, front: u32, i: u32, j: u32) -> &RoaringBitmap {
        self.db.mirrors[mirror].set(&self.layout, self.mirror_front(front), i, j)
    }

    pub fn lookup(&self, scene: &Scene, camera: &Camera) -> Lookup {
        let start = Instant::now();
        let Some(cell) = self.grid.locate(camera.eye) else {
            return Lookup::Fallback(Fallback::OutsideRegion { eye: camera.eye });
        };
        let pvs = &self.db.cells[cell];
        if !pvs.is_baked() {
            return Lookup::Fallback(Fallback::UnbakedCell { eye: camera.eye, cell });
        }
        let params = self.db.header.params;
        let g = params.face_grid;
        let vbox = self.grid.view_box(cell, params.box_scale);
        let planes = frustum_planes(&camera.view_projection_f64());
        // Each kept patch's runs are added to one dense set over the cluster table; its beams
        // are gathered and unioned at once (`MultiOps`: one pass per container).
        let mut direct = DenseIds::new(self.cluster_sizes.len() as u32);
        let mut beam_sets = Vec::new();
        let mut patches_kept = 0;
        let mut kept = Vec::new();
        for (f, face) in FACES.iter().enumerate() {
            kept.clear();
            visible_patches(camera.eye, &face.rect(&vbox), g, &planes, &mut kept);
            for &k in &kept {
                let patch = f * (g * g) as usize + k as usize;
                for &(first, last) in self.patch_runs.get(self.cell_first[cell] + self.patch_index(cell, patch)) {
                    direct.insert_run(first, last);
                }
                beam_sets.extend(pvs.beams.get(patch));
                patches_kept += 1;
            }
        }
        let beams = beam_sets.union();
        let mut direct_ids: Vec<u32> = direct.iter().collect();
        if let Some(Fault::DropEntries(share)) = self.fault {
            let keep = |k: &u32| (k.wrapping_mul(0x9e37_79b9) >> 16) as f32 / 65536.0 >= share;
            direct_ids.retain(keep);
        }
        // Reflected sets: G(B_in(q, p')) = F_m[q, mirror(p')] over the beams of the cell, per
        // mirror that a kept patch's beam reaches (only those get a reflection pass). The union
        // over all of the cell's beams is made at load: each pass culls it to its mirror's
        // rectangle, which leaves what the kept beams' union leaves but for 0–2 % (measured,
        // docs/METHOD.md §5), and a frame then unions nothing per beam.
        let mut reached = vec![false; scene.mirrors.len()];
        for code in &beams {
            let (c, _) = self.layout.decode_beam(code);
            reached[c.mirror as usize] |= self.db.mirrors[c.mirror as usize].baked;
        }
        let polygons = direct_ids.iter().map(|&k| self.cluster_sizes[k as usize] as u64).sum();
        let direct = ClusterList { ids: direct_ids, polygons };
        let mut stats = PvsStats {
            cell,
            patches_kept,
            patches_total: 6 * g * g,
            incident_beams: beams.len() as u32,
            polygons_direct: direct.polygons,
            clusters_direct: direct.ids.len() as u64,
            ..Default::default()
        };
        let mut reflected = Vec::new();
        for (m, reached) in reached.into_iter().enumerate() {
            let Some(set) = self.cell_reflected[cell][m].as_ref().filter(|_| reached) else { continue };
            stats.polygons_reflected += set.polygons;
            stats.clusters_reflected += set.ids.len() as u64;
            stats.mirrors_reflected.push(scene.mirrors[m].name.clone());
            reflected.push((MirrorId::from_index(m), set.ids.clone()));
        }
        stats.cull_seconds = start.elapsed().as_secs_f64();
        Lookup::Sets(VisibleSet { unit: SetUnit::Clusters, direct: direct.ids, reflected }, stats)
    }
}

#[cfg(test)]
mod tests {
    //! The lookup against a hand-made database whose sets are known, so every statistic it
    //! reports (stats.json's `pvs`, Table 1's overlay columns) is checked against a count made
    //! here from the database's own fields, not through the lookup.

    use std::collections::BTreeSet;

    use super::*;
    use crate::ids::PolygonId;
    use crate::pvs::database::DatabaseHeader;
    use crate::pvs::mirrors::MirrorCell;
    use crate::pvs::sets::{CellPvs, MirrorPvs};
    use crate::pvs::{BakeParams, Clusters, Preset};

    use crate::scene::bundled as scene;

    /// The ordinary (non-mirror) polygons of the scene, ascending.
    fn ordinary(scene: &Scene) -> Vec<u32> {
        (1..=scene.polygon_count() as u32).filter(|&id| scene.mirror_of(PolygonId(id)).is_none()).collect()
    }

    /// Patch `p` of every cell sees ordinary polygon `p mod n`; every fifth patch also sees
    /// mirror 0's cell (0, 0); every third patch has one incident beam, on mirror `p mod 2`,
    /// cell (0, 0), front patch `p mod patches`. Reflected set k (back patch, mirror cell) of
    /// either mirror holds ordinary polygon `k mod n`.
    struct Known {
        scene: Scene,
        layout: MirrorLayout,
        ordinary: Vec<u32>,
    }

    impl Known {
        fn patch_polygon(&self, p: usize) -> u32 {
            self.ordinary[p % self.ordinary.len()]
        }

        fn beam(&self, p: usize) -> Option<(MirrorCell, u32)> {
            (p % 3 == 0).then(|| {
                (MirrorCell { mirror: (p % 2) as u32, i: 0, j: 0 }, p as u32 % self.layout.patches_per_half_box())
            })
        }

        fn database(&self, params: BakeParams) -> PvsDatabase {
            let n = params.patches_per_cell();
            let mirror_cell = self.layout.cell_id(MirrorCell { mirror: 0, i: 0, j: 0 });
            let cell = |_: usize| CellPvs {
                samples: 1,
                renders: 6,
                patches: (0..n)
                    .map(|p| {
                        let mut s: RoaringBitmap = [self.patch_polygon(p)].into_iter().collect();
                        if p % 5 == 0 {
                            s.insert(mirror_cell);
                        }
                        s
                    })
                    .collect(),
                beams: (0..n)
                    .map(|p| self.beam(p).map(|(c, f)| self.layout.beam_code(c, f)).into_iter().collect())
                    .collect(),
            };
            let sets = (self.layout.patches_per_half_box() * self.layout.cells_per_mirror()) as usize;
            let mirror = || MirrorPvs {
                baked: true,
                samples: vec![1; self.layout.patches_per_half_box() as usize],
                sets: (0..sets).map(|k| [self.ordinary[k % self.ordinary.len()]].into_iter().collect()).collect(),
            };
            let grid = CellGrid::new(self.scene.view_region, params.cells);
            PvsDatabase {
                header: DatabaseHeader {
                    scene: self.scene.name.clone(),
                    scene_hash: self.scene.content_hash().to_string(),
                    params,
                    region: self.scene.view_region,
                    source: crate::pvs::params::SourceName::Ray,
                    renders: 0,
                    ids: crate::pvs::SetIds::Polygons,
                },
                cells: (0..grid.cell_count()).map(cell).collect(),
                mirrors: vec![mirror(), mirror()],
            }
        }
    }

    /// Two-mirrors (2 mirrors, 8 view cells) unless named otherwise.
    fn known(preset: Preset) -> (Known, PvsRuntime) {
        known_in("two-mirrors", preset)
    }

    fn known_in(name: &str, preset: Preset) -> (Known, PvsRuntime) {
        let scene = scene(name);
        let params = BakeParams::for_scene(preset, &scene);
        let layout = MirrorLayout::new(&scene, params.mirror_grid, params.patch_grid);
        let k = Known { ordinary: ordinary(&scene), layout, scene };
        assert_eq!(k.scene.mirrors.len(), 2);
        let runtime = PvsRuntime::new(&k.scene, k.database(params)).unwrap();
        (k, runtime)
    }

    fn camera(scene: &Scene) -> Camera {
        let view = if scene.views.contains_key("oblique") { "oblique" } else { "hall-floor" };
        scene.views[view].camera(64, 48, scene.near)
    }

    /// The lookup's sets, in the polygons of their clusters.
    fn sets(scene: &Scene, l: Lookup) -> (VisibleSet, PvsStats) {
        match l {
            Lookup::Sets(s, stats) => {
                assert_eq!(s.unit, SetUnit::Clusters);
                (s.to_polygons(scene.clusters()), stats)
            }
            Lookup::Fallback(f) => panic!("{f}"),
        }
    }

    /// `set`'s polygons grown to whole draw clusters: what the walkthrough draws for it.
    fn whole_clusters(scene: &Scene, set: &BTreeSet<u32>) -> BTreeSet<u32> {
        let t = scene.clusters();
        set.iter().flat_map(|&id| t.members(t.cluster_of(PolygonId(id)))).collect()
    }

    /// Counts the lookup must report, from the database's fields and the quadtree directly: the
    /// polygon sets as stored (the walkthrough draws them in whole clusters, `whole_clusters`).
    fn expected(k: &Known, rt: &PvsRuntime, cam: &Camera) -> (usize, Vec<usize>, BTreeSet<u32>, Vec<BTreeSet<u32>>) {
        let params = rt.db.header.params;
        let grid = CellGrid::new(k.scene.view_region, params.cells);
        let cell = grid.locate(cam.eye).expect("the view's eye is in the region");
        let g = params.face_grid;
        let vbox = grid.view_box(cell, params.box_scale);
        let planes = frustum_planes(&cam.view_projection_f64());
        let mut kept = Vec::new();
        for (f, face) in FACES.iter().enumerate() {
            let mut out = Vec::new();
            visible_patches(cam.eye, &face.rect(&vbox), g, &planes, &mut out);
            kept.extend(out.iter().map(|&p| f * (g * g) as usize + p as usize));
        }
        let mut direct: BTreeSet<u32> = kept.iter().map(|&p| k.patch_polygon(p)).collect();
        if kept.iter().any(|p| p % 5 == 0) {
            direct.extend(k.scene.mirrors[0].polygon_ids.iter().map(|id| id.0));
        }
        // A mirror that a kept patch's beam reaches draws the reflected sets of every beam of the
        // cell (all its patches'); the others draw nothing.
        let reached: BTreeSet<u32> = kept.iter().filter_map(|&p| k.beam(p)).map(|(c, _)| c.mirror).collect();
        let mut reflected = vec![BTreeSet::new(); 2];
        let patches = rt.db.cells[cell].patches.len();
        for (c, front) in (0..patches).filter_map(|p| k.beam(p)).filter(|(c, _)| reached.contains(&c.mirror)) {
            let index = (front * k.layout.cells_per_mirror()) as usize; // cell (0, 0)
            reflected[c.mirror as usize].insert(k.ordinary[index % k.ordinary.len()]);
        }
        (cell, kept, direct, reflected)
    }

    #[test]
    fn lookup_statistics_match_counts_made_from_the_database() {
        let (k, rt) = known(Preset::Paper);
        let cam = camera(&k.scene);
        let (cell, kept, direct, reflected) = expected(&k, &rt, &cam);
        let (direct, reflected): (BTreeSet<u32>, Vec<BTreeSet<u32>>) =
            (whole_clusters(&k.scene, &direct), reflected.iter().map(|r| whole_clusters(&k.scene, r)).collect());
        let (sets, stats) = sets(&k.scene, rt.lookup(&k.scene, &cam));
        let g = rt.db.header.params.face_grid;
        // Known, non-zero answers: some patches culled, some kept, beams on both mirrors.
        assert!(!kept.is_empty() && kept.len() < rt.db.cells[cell].patches.len(), "{} kept", kept.len());
        assert!(reflected.iter().all(|r| !r.is_empty()), "{reflected:?}");
        assert_eq!(stats.cell, cell);
        assert_eq!(stats.patches_total as usize, rt.db.cells[cell].patches.len());
        assert_eq!(stats.patches_total, 6 * g * g);
        assert_eq!(stats.patches_kept as usize, kept.len());
        let beams: BTreeSet<u32> =
            kept.iter().filter_map(|&p| k.beam(p)).map(|(c, f)| k.layout.beam_code(c, f)).collect();
        assert!(beams.len() > 1);
        assert_eq!(stats.incident_beams as usize, beams.len());
        assert_eq!(sets.direct.iter().copied().collect::<BTreeSet<_>>(), direct);
        assert_eq!(sets.direct.len(), direct.len(), "no duplicates");
        assert_eq!(stats.polygons_direct as usize, direct.len());
        assert!(direct.len() > 2 && direct.contains(&k.scene.mirrors[0].polygon_ids[0].0));
        assert_eq!(sets.reflected.len(), 2);
        for (m, s) in &sets.reflected {
            assert_eq!(s.iter().copied().collect::<BTreeSet<_>>(), reflected[m.index()], "mirror {m:?}");
        }
        assert_eq!(stats.polygons_reflected as usize, reflected.iter().map(BTreeSet::len).sum::<usize>());
        let names: Vec<String> = k.scene.mirrors.iter().map(|m| m.name.clone()).collect();
        assert_eq!(stats.mirrors_reflected, names);
        assert!(stats.cull_seconds >= 0.0);
    }

    #[test]
    fn a_mirror_without_beams_or_unbaked_gets_no_reflected_set() {
        let (k, mut rt) = known(Preset::Paper);
        let cam = camera(&k.scene);
        let (_, _, direct, reflected) = expected(&k, &rt, &cam);
        let (direct, reflected) = (whole_clusters(&k.scene, &direct), whole_clusters(&k.scene, &reflected[0]));
        rt.db.mirrors[1].baked = false;
        let (sets, stats) = sets(&k.scene, rt.lookup(&k.scene, &cam));
        assert_eq!(sets.reflected.len(), 1);
        assert_eq!(sets.reflected[0].0.index(), 0);
        assert_eq!(stats.polygons_reflected as usize, reflected.len());
        assert_eq!(stats.mirrors_reflected, vec![k.scene.mirrors[0].name.clone()]);
        // The beams are still counted: they are what the cell's patches hold.
        assert!(stats.incident_beams > 1);
        assert_eq!(stats.polygons_direct as usize, direct.len());
    }

    #[test]
    fn widened_lookup_is_the_stored_set_grown_by_its_clusters() {
        // Paper-hall: two-mirrors' wall strips are lone clusters with no neighbours.
        let (k, rt) = known_in("paper-hall", Preset::Accurate);
        let cam = camera(&k.scene);
        let (_, _, _, reflected) = expected(&k, &rt, &cam);
        let clusters = Clusters::of(&k.scene, rt.db.header.params.cluster_polygons);
        let grow = |s: &BTreeSet<u32>| -> BTreeSet<u32> {
            whole_clusters(&k.scene, &clusters.widen(&s.iter().copied().collect(), k.layout.base_id).iter().collect())
        };
        // Every patch sees one polygon only, one whose clusters have something to add.
        let one = *k
            .ordinary
            .iter()
            .find(|&&id| grow(&BTreeSet::from([id])).len() > whole_clusters(&k.scene, &BTreeSet::from([id])).len())
            .expect("a clustered polygon");
        // The runtime holds its database in clusters: the polygon sets are edited in a fresh one.
        let mut db = k.database(rt.db.header.params);
        for cell in &mut db.cells {
            cell.patches.iter_mut().for_each(|s| *s = [one].into_iter().collect());
        }
        let rt = PvsRuntime::new(&k.scene, db).unwrap();
        let direct = BTreeSet::from([one]);
        let (sets, stats) = sets(&k.scene, rt.lookup(&k.scene, &cam));
        let wide = grow(&direct);
        assert!(wide.len() > whole_clusters(&k.scene, &direct).len(), "the clusters must add polygons here");
        assert_eq!(sets.direct.iter().copied().collect::<BTreeSet<_>>(), wide);
        assert_eq!(stats.polygons_direct as usize, wide.len());
        let wide_reflected: usize = reflected.iter().map(|r| grow(r).len()).sum();
        assert_eq!(stats.polygons_reflected as usize, wide_reflected);
        // Without widening (the paper preset) the sets are drawn as stored, in whole clusters.
        let (k, rt) = known_in("paper-hall", Preset::Paper);
        assert_eq!(rt.db.header.params.cluster_polygons, 0);
        let mut db = k.database(rt.db.header.params);
        for cell in &mut db.cells {
            cell.patches.iter_mut().for_each(|s| *s = [one].into_iter().collect());
        }
        let rt = PvsRuntime::new(&k.scene, db).unwrap();
        let (stored, stored_stats) = super::tests::sets(&k.scene, rt.lookup(&k.scene, &camera(&k.scene)));
        let own = whole_clusters(&k.scene, &BTreeSet::from([one]));
        assert_eq!(stored.direct, own.iter().copied().collect::<Vec<_>>());
        assert_eq!(stored_stats.polygons_direct as usize, own.len());
        assert_eq!(stored_stats.clusters_direct, 1);
    }

    #[test]
    fn fallbacks_name_the_eye_and_the_cell() {
        let (k, mut rt) = known(Preset::Paper);
        let mut cam = camera(&k.scene);
        let cell = rt.grid().locate(cam.eye).unwrap();
        rt.db.cells[cell].samples = 0;
        let Lookup::Fallback(f) = rt.lookup(&k.scene, &cam) else { panic!("an unbaked cell has no sets") };
        assert_eq!(f, Fallback::UnbakedCell { eye: cam.eye, cell });
        assert!(f.to_string().contains(&format!("view cell {cell}, which was not baked")), "{f}");
        cam.eye = k.scene.view_region.max + glam::Vec3::splat(1.0);
        let Lookup::Fallback(f) = rt.lookup(&k.scene, &cam) else { panic!("outside the region") };
        assert_eq!(f, Fallback::OutsideRegion { eye: cam.eye });
        assert!(f.to_string().ends_with("is outside the view region"), "{f}");
    }

    #[test]
    fn faults_read_the_neighbouring_index_and_drop_a_share() {
        let (k, mut rt) = known(Preset::Paper);
        let n = rt.db.cells[0].patches.len();
        rt.set_fault(Some(Fault::ShiftPatch));
        assert_eq!(rt.patch_set(0, 4), &rt.db.cells[0].patches[5]);
        assert_eq!(rt.patch_set(0, n - 1), &rt.db.cells[0].patches[0]);
        rt.set_fault(Some(Fault::WrongMirrorPatch));
        let last = k.layout.patches_per_half_box() - 1;
        assert_eq!(rt.mirror_set(1, 2, 0, 0), rt.db.mirrors[1].set(&k.layout, 3, 0, 0));
        assert_eq!(rt.mirror_set(1, last, 0, 0), rt.db.mirrors[1].set(&k.layout, 0, 0, 0));
        assert_ne!(rt.mirror_set(1, 2, 0, 0), rt.db.mirrors[1].set(&k.layout, 2, 0, 0));
        let cam = camera(&k.scene);
        let direct = |rt: &mut PvsRuntime, f: Option<Fault>| {
            rt.set_fault(f);
            sets(&k.scene, rt.lookup(&k.scene, &cam)).0.direct
        };
        let all = direct(&mut rt, None);
        assert_eq!(direct(&mut rt, Some(Fault::DropEntries(0.0))), all);
        assert!(direct(&mut rt, Some(Fault::DropEntries(1.0))).is_empty());
        let half = direct(&mut rt, Some(Fault::DropEntries(0.5)));
        assert!(!half.is_empty() && half.len() < all.len() && half.iter().all(|id| all.contains(id)));
    }
}
