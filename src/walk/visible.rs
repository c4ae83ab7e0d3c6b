//! The runtime PVS lookup (docs/METHOD.md §5, steps 1–2 and the reflected sets of step 4): the
//! eye's view cell, its face patches culled against the frustum by the per-face quadtrees, the
//! union of their F sets and incident beams, the direct set split into ordinary polygons and
//! mirror cells, and per mirror with beams the reflected set ∪ F_m[q, mirror(p')].

use std::time::Instant;

use roaring::{MultiOps, RoaringBitmap};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::{frustum_planes, Camera};
use crate::gpu::VisibleSet;
use crate::ids::{MirrorId, PolygonId};
use crate::pvs::cells::{CellGrid, FACES};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::quadtree::visible_patches;
use crate::pvs::Clusters;
use crate::pvs::PvsDatabase;
use crate::scene::Scene;

/// What the PVS lookup found for one eye and frustum (the paper's Table 1 columns among them).
#[derive(Clone, Debug, Default, Serialize)]
pub struct PvsStats {
    pub cell: usize,
    pub patches_kept: u32,
    pub patches_total: u32,
    pub incident_beams: u32,
    /// Polygons of the direct set (mirror polygons included where one of their cells is seen).
    pub polygons_direct: u64,
    /// Polygons of the reflected sets, summed over mirrors.
    pub polygons_reflected: u64,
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

/// A loaded database ready for per-frame lookups.
pub struct PvsRuntime {
    pub db: PvsDatabase,
    grid: CellGrid,
    layout: MirrorLayout,
    /// Per mirror, its polygon ids (drawn whole when any of its cells is in a set).
    mirror_polygons: Vec<Vec<u32>>,
    /// The clusters looked-up sets are widened to (`cluster_polygons` > 0).
    clusters: Option<Clusters>,
    /// Test-only fault injection (see [`Fault`]).
    pub fault: Option<Fault>,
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
        Ok(PvsRuntime {
            grid: db.grid(),
            layout,
            mirror_polygons: scene.mirrors.iter().map(|m| m.polygon_ids.iter().map(|id| id.0).collect()).collect(),
            clusters: (p.cluster_polygons > 0).then(|| Clusters::of(scene, p.cluster_polygons)),
            db,
            fault: None,
        })
    }

    /// `set` as the walkthrough draws it: widened to the clusters near its polygons where the
    /// database asks for clusters (`cluster_polygons`), else as stored.
    pub fn widened<'s>(&self, set: &'s RoaringBitmap) -> std::borrow::Cow<'s, RoaringBitmap> {
        match &self.clusters {
            Some(c) => std::borrow::Cow::Owned(c.widen(set, self.layout.base_id)),
            None => std::borrow::Cow::Borrowed(set),
        }
    }

    /// Reads the database at `path`, checking it against `scene` (magic, version, checksums,
    /// scene hash).
    pub fn load(scene: &Scene, path: &std::path::Path) -> Result<PvsRuntime> {
        let db = PvsDatabase::read(path, scene.content_hash())?;
        db.validate_for(scene, path)?;
        PvsRuntime::checked(scene, db)
    }

    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// F(V, M) of face patch `patch` of `cell`, as the runtime reads it.
    pub fn patch_set(&self, cell: usize, patch: usize) -> &RoaringBitmap {
        let pvs = &self.db.cells[cell];
        let patch = if self.fault == Some(Fault::ShiftPatch) { (patch + 1) % pvs.patches.len() } else { patch };
        &pvs.patches[patch]
    }

    /// G(B_in(q, p')) = F_m[q, mirror(p')] for mirror cell (i, j) of `mirror` and front patch
    /// `front` (back patch p is stored under its front twin's index), as the runtime reads it.
    pub fn mirror_set(&self, mirror: usize, front: u32, i: u32, j: u32) -> &RoaringBitmap {
        let front = if self.fault == Some(Fault::WrongMirrorPatch) {
            (front + 1) % self.layout.patches_per_half_box()
        } else {
            front
        };
        self.db.mirrors[mirror].set(&self.layout, front, i, j)
    }

    /// Adds `ids` to `out`: polygon ids as they are, mirror-cell ids as their mirror's polygons.
    fn add_ids(&self, ids: &RoaringBitmap, out: &mut RoaringBitmap) {
        let polygons = ids.range(..self.layout.base_id);
        out.extend(polygons);
        let mut mirrors_seen = vec![false; self.mirror_polygons.len()];
        for id in ids.range(self.layout.base_id..) {
            if let Some(c) = self.layout.decode(id) {
                mirrors_seen[c.mirror as usize] = true;
            }
        }
        for (m, seen) in mirrors_seen.iter().enumerate() {
            if *seen {
                out.extend(self.mirror_polygons[m].iter().copied());
            }
        }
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
        // Sets are gathered first and unioned at once (`MultiOps`): one pass per container
        // instead of a reallocation per `|=`.
        let (mut direct_sets, mut beam_sets) = (Vec::new(), Vec::new());
        let mut kept = Vec::new();
        for (f, face) in FACES.iter().enumerate() {
            kept.clear();
            visible_patches(camera.eye, &face.rect(&vbox), g, &planes, &mut kept);
            for &k in &kept {
                let patch = f * (g * g) as usize + k as usize;
                direct_sets.push(self.patch_set(cell, patch));
                beam_sets.extend(pvs.beams.get(patch));
            }
        }
        let patches_kept = direct_sets.len() as u32;
        let (direct_ids, beams) = (direct_sets.union(), beam_sets.union());
        let mut direct = RoaringBitmap::new();
        self.add_ids(&direct_ids, &mut direct);
        let mut direct = self.widened(&direct).into_owned();
        if let Some(Fault::DropEntries(share)) = self.fault {
            let keep = |id: &u32| (id.wrapping_mul(0x9e37_79b9) >> 16) as f32 / 65536.0 >= share;
            direct = direct.iter().filter(keep).collect();
        }
        // Reflected sets: G(B_in(q, p')) = F_m[q, mirror(p')]; back patch p is stored under
        // its front twin's index.
        let mut reflected_sets: Vec<Vec<&RoaringBitmap>> = vec![Vec::new(); scene.mirrors.len()];
        for code in &beams {
            let (c, front) = self.layout.decode_beam(code);
            if !self.db.mirrors[c.mirror as usize].baked {
                continue;
            }
            reflected_sets[c.mirror as usize].push(self.mirror_set(c.mirror as usize, front, c.i, c.j));
        }
        let reflected_ids: Vec<Option<RoaringBitmap>> =
            reflected_sets.into_iter().map(|sets| (!sets.is_empty()).then(|| sets.union())).collect();
        let mut stats = PvsStats {
            cell,
            patches_kept,
            patches_total: 6 * g * g,
            incident_beams: beams.len() as u32,
            polygons_direct: direct.len(),
            ..Default::default()
        };
        let mut reflected = Vec::new();
        for (m, ids) in reflected_ids.iter().enumerate() {
            if let Some(ids) = ids {
                let mut set = RoaringBitmap::new();
                self.add_ids(ids, &mut set);
                let set = self.widened(&set);
                stats.polygons_reflected += set.len();
                stats.mirrors_reflected.push(scene.mirrors[m].name.clone());
                reflected.push((MirrorId::from_index(m), set.iter().map(PolygonId).collect()));
            }
        }
        stats.cull_seconds = start.elapsed().as_secs_f64();
        Lookup::Sets(VisibleSet { direct: direct.iter().map(PolygonId).collect(), reflected }, stats)
    }
}
