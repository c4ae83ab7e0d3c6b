//! The baked sets themselves, as the database stores them and the walkthrough reads them: per
//! view cell and face patch the polygons and mirror cells seen (map F) with the incident beams,
//! per mirror and back half-box patch and mirror cell the reflected PVS (map G).

use roaring::RoaringBitmap;

use super::mirrors::MirrorLayout;
use super::params::BakeParams;

/// The baked sets of one view cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellPvs {
    /// Eye points rendered.
    pub samples: u32,
    /// Face renders made (converged faces are no longer rendered).
    pub renders: u32,
    /// `patches[face * g² + j * g + i]`: patch (i, j) of the face image (j = image row):
    /// polygon ids and mirror-cell ids seen through it.
    pub patches: Vec<RoaringBitmap>,
    /// Per patch, the incident beams its pixels see: [`MirrorLayout::beam_code`]s of
    /// (mirror cell, front half-box patch). Empty for scenes without mirrors.
    pub beams: Vec<RoaringBitmap>,
}

impl CellPvs {
    /// A cell that was not sampled (unwalkable): zero samples, empty sets.
    pub fn skipped(params: &BakeParams, with_beams: bool) -> CellPvs {
        let n = params.patches_per_cell();
        CellPvs {
            samples: 0,
            renders: 0,
            patches: vec![RoaringBitmap::new(); n],
            beams: vec![RoaringBitmap::new(); if with_beams { n } else { 0 }],
        }
    }

    /// Was this cell sampled? (Skipped cells have no samples.)
    pub fn is_baked(&self) -> bool {
        self.samples > 0
    }

    pub fn union(&self) -> RoaringBitmap {
        self.patches.iter().fold(RoaringBitmap::new(), |a, b| a | b)
    }

    /// Records `id`, seen along `ray` (built only for a mirror cell), into face patch `patch`'s
    /// set, and a mirror cell's incident beam (the cell, the front patch of the ray's line)
    /// beside it: how every bake sample of F is recorded. Returns the new entries.
    pub fn record(
        &mut self,
        scene: &crate::scene::Scene,
        layout: &MirrorLayout,
        patch: usize,
        id: u32,
        ray: impl FnOnce() -> crate::geometry::Ray,
    ) -> u32 {
        let mut added = self.patches[patch].insert(id) as u32;
        if let Some(c) = layout.decode(id) {
            let mirror = &scene.mirrors[c.mirror as usize];
            let ray = ray();
            if let Some(t) = mirror.plane.intersect_ray(ray.origin, ray.dir) {
                if let Some(front) = layout.exit_patch(mirror, ray.origin + ray.dir * t, ray.origin) {
                    added += self.beams[patch].insert(layout.beam_code(c, front)) as u32;
                }
            }
        }
        added
    }
}

/// G of one mirror.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorPvs {
    /// False for a mirror no view cell sees (nothing computed, nothing stored).
    pub baked: bool,
    /// Eye points rendered per back patch.
    pub samples: Vec<u32>,
    /// `sets[p * n_q² + j * n_q + i]` = F_m[(i, j), p].
    pub sets: Vec<RoaringBitmap>,
}

impl MirrorPvs {
    pub fn unbaked() -> Self {
        MirrorPvs { baked: false, samples: Vec::new(), sets: Vec::new() }
    }

    pub fn set(&self, layout: &MirrorLayout, patch: u32, i: u32, j: u32) -> &RoaringBitmap {
        &self.sets[layout.g_set_index(patch, i, j)]
    }
}
