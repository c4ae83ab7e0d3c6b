//! Map F (ALGORITHM.md §2): per view cell and face patch, the union over sampled eye points of
//! the polygons seen through the patch. One off-axis ID render per face per eye point; pixel
//! block (i, j) of a face image is patch (i, j) whatever the eye.

use glam::Vec3;
use roaring::RoaringBitmap;

use super::cells::{CellGrid, FACES};
use super::id_source::IdSource;
use super::params::BakeParams;
use crate::error::Result;
use crate::geometry::OffAxisFrustum;
use crate::util::Rng;

/// The baked sets of one view cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellPvs {
    /// Eye points rendered.
    pub samples: u32,
    /// Face renders made (converged faces are no longer rendered).
    pub renders: u32,
    /// `patches[face * g² + j * g + i]`: patch (i, j) of the face image (j = image row).
    pub patches: Vec<RoaringBitmap>,
}

impl CellPvs {
    pub fn union(&self) -> RoaringBitmap {
        self.patches.iter().fold(RoaringBitmap::new(), |a, b| a | b)
    }
}

/// Stratified eye points in a cell: a Halton (2, 3, 5) sequence with a seeded random shift
/// (Cranley–Patterson), so any prefix is well spread and the same seed gives the same points.
pub fn eye_point(bounds: &crate::geometry::Aabb, k: u32, shift: Vec3) -> Vec3 {
    fn halton(mut i: u32, b: u32) -> f32 {
        let (mut f, mut r) = (1.0f32, 0.0f32);
        while i > 0 {
            f /= b as f32;
            r += f * (i % b) as f32;
            i /= b;
        }
        r
    }
    let h = Vec3::new(halton(k + 1, 2), halton(k + 1, 3), halton(k + 1, 5));
    let u = (h + shift).fract();
    // Stay a hair inside the cell.
    let size = bounds.size();
    bounds.min + size * (u * 0.998 + 0.001)
}

/// Bakes F for one cell with `source`; eye points are drawn in batches.
pub fn bake_cell(source: &mut dyn IdSource, grid: &CellGrid, cell: usize, params: &BakeParams, near: f32) -> Result<CellPvs> {
    let g = params.face_grid;
    let s = params.face_res / g;
    let bounds = grid.cell_bounds(cell);
    let vbox = grid.view_box(cell, params.box_scale);
    let mut rng = Rng::for_stream(params.seed, cell as u64);
    let shift = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
    let mut pvs = CellPvs { samples: 0, renders: 0, patches: vec![RoaringBitmap::new(); params.patches_per_cell()] };
    // Per face: consecutive eye points that added nothing.
    let mut idle = [0u32; 6];
    let per_batch = (super::id_source::GPU_BATCH / 6).max(1) as u32;
    while pvs.samples < params.max_samples {
        let active: Vec<usize> = (0..6).filter(|&f| pvs.samples < params.min_samples || idle[f] < params.stop_after).collect();
        if active.is_empty() {
            break;
        }
        let n = per_batch.min(params.max_samples - pvs.samples);
        let mut frusta = Vec::new();
        for k in 0..n {
            let eye = eye_point(&bounds, pvs.samples + k, shift);
            for &f in &active {
                let rect = FACES[f].rect(&vbox);
                let mut fr = OffAxisFrustum { eye, rect, width: params.face_res, height: params.face_res, near: 0.0 };
                fr.near = near.min(fr.plane_distance() * 0.5);
                frusta.push(fr);
            }
        }
        let images = source.render_batch(&frusta)?;
        for (k, chunk) in images.chunks(active.len()).enumerate() {
            for (img, &f) in chunk.iter().zip(&active) {
                let mut grew = false;
                for (p, &id) in img.iter().enumerate() {
                    if id == 0 {
                        continue;
                    }
                    let (x, y) = (p as u32 % params.face_res, p as u32 / params.face_res);
                    let patch = f * (g * g) as usize + ((y / s) * g + x / s) as usize;
                    grew |= pvs.patches[patch].insert(id);
                }
                idle[f] = if grew { 0 } else { idle[f] + 1 };
                pvs.renders += 1;
            }
            let _ = k;
            pvs.samples += 1;
        }
    }
    Ok(pvs)
}
