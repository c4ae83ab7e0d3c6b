//! Map F (docs/METHOD.md §2): per view cell and face patch, the union over sampled eye points of
//! the polygons seen through the patch. One off-axis ID render per face per eye point; pixel
//! block (i, j) of a face image is patch (i, j) whatever the eye.

use glam::Vec3;
use roaring::RoaringBitmap;

use super::convergence::Convergence;
use super::refine::refine;
use super::source::IdSource;
use crate::error::Result;
use crate::geometry::{OffAxisFrustum, Ray};
use crate::pvs::cells::{CellGrid, FACES};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::params::BakeParams;
use crate::pvs::CellPvs;
use crate::scene::NO_MIRROR;
use crate::tracer::inside_solid;
use crate::util::Rng;
use crate::world::World;

/// The radical inverse of `i` in base `b` (the Halton sequence's coordinate).
pub fn halton(mut i: u32, b: u32) -> f32 {
    let (mut f, mut r) = (1.0f32, 0.0f32);
    while i > 0 {
        f /= b as f32;
        r += f * (i % b) as f32;
        i /= b;
    }
    r
}

/// Stratified eye points in a cell: a Halton (2, 3, 5) sequence with a seeded random shift
/// (Cranley–Patterson), so any prefix is well spread and the same seed gives the same points.
pub fn eye_point(bounds: &crate::geometry::Aabb, k: u32, shift: Vec3) -> Vec3 {
    let h = Vec3::new(halton(k + 1, 2), halton(k + 1, 3), halton(k + 1, 5));
    let u = (h + shift).fract();
    // Stay a hair inside the cell.
    let size = bounds.size();
    bounds.min + size * (u * 0.998 + 0.001)
}

/// Candidate eye points tried per eye point before the cell's free space counts as too small
/// to find (eye points inside solid geometry are not sampled).
const EYE_TRIES: u32 = 16;

/// The per-cell seeded shift of the eye-point sequence.
fn eye_shift(params: &BakeParams, cell: usize) -> Vec3 {
    let mut rng = Rng::for_stream(params.seed, cell as u64);
    Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
}

/// The eye points a cell is sampled at, in order: the shifted Halton sequence with points
/// inside solid geometry skipped; ends after [`EYE_TRIES`] rejections in a row.
pub struct EyePoints<'w> {
    world: &'w World,
    bounds: crate::geometry::Aabb,
    shift: Vec3,
    candidate: u32,
    /// Candidates skipped so far for being inside solid geometry.
    pub rejected: u32,
}

impl<'w> EyePoints<'w> {
    pub fn new(world: &'w World, grid: &CellGrid, cell: usize, params: &BakeParams) -> Self {
        EyePoints { world, bounds: grid.cell_bounds(cell), shift: eye_shift(params, cell), candidate: 0, rejected: 0 }
    }
}

impl Iterator for EyePoints<'_> {
    type Item = Vec3;
    fn next(&mut self) -> Option<Vec3> {
        for _ in 0..EYE_TRIES {
            let e = eye_point(&self.bounds, self.candidate, self.shift);
            self.candidate += 1;
            if !inside_solid(self.world, e) {
                return Some(e);
            }
            self.rejected += 1;
        }
        None
    }
}

/// F of one cell and what sampling it skipped.
#[derive(Clone, Debug)]
pub struct CellBake {
    pub pvs: CellPvs,
    /// Eye points not sampled because they were inside solid geometry.
    pub rejected_eyes: u32,
}

/// Bakes F for one cell with `source`; eye points are drawn in batches, those inside solid
/// geometry replaced by the next point of the sequence.
pub fn bake_cell(
    source: &mut dyn IdSource,
    world: &World,
    layout: &MirrorLayout,
    grid: &CellGrid,
    cell: usize,
    params: &BakeParams,
) -> Result<CellBake> {
    let scene = &world.scene;
    let near = scene.near;
    let g = params.face_grid;
    let s = params.face_res / g;
    let vbox = grid.view_box(cell, params.box_scale);
    let mut eye_points = EyePoints::new(world, grid, cell, params);
    let beams_wanted = !scene.mirrors.is_empty();
    let mut pvs = CellPvs {
        samples: 0,
        renders: 0,
        patches: vec![RoaringBitmap::new(); params.patches_per_cell()],
        beams: vec![RoaringBitmap::new(); if beams_wanted { params.patches_per_cell() } else { 0 }],
    };
    let mut faces: Vec<Convergence> = (0..6).map(|_| Convergence::new(params)).collect();
    let per_batch = (super::source::RENDERS_PER_CALL / 6).max(1) as u32;
    while pvs.samples < params.max_samples {
        let active: Vec<usize> =
            (0..6).filter(|&f| pvs.samples < params.min_samples || !faces[f].converged()).collect();
        if active.is_empty() {
            break;
        }
        let n = per_batch.min(params.max_samples - pvs.samples);
        let eyes: Vec<Vec3> = eye_points.by_ref().take(n as usize).collect();
        if eyes.is_empty() {
            break;
        }
        let mut frusta = Vec::new();
        for &eye in &eyes {
            for &f in &active {
                let rect = FACES[f].rect(&vbox);
                let mut fr = OffAxisFrustum { eye, rect, width: params.face_res, height: params.face_res, near: 0.0 };
                fr.near = near.min(fr.plane_distance() * 0.5);
                frusta.push(fr);
            }
        }
        let images = source.render_batch(&frusta)?;
        for (k, chunk) in images.chunks(active.len()).enumerate() {
            for ((img, &f), frustum) in chunk.iter().zip(&active).zip(&frusta[k * active.len()..]) {
                let mut added = 0u32;
                // `ray`: the refinement ray that saw `id`; None for the texel's own, built only
                // where a mirror cell needs its beam.
                let mut record = |p: u32, id: u32, ray: Option<Ray>| {
                    let (x, y) = (p % params.face_res, p / params.face_res);
                    let patch = f * (g * g) as usize + ((y / s) * g + x / s) as usize;
                    added += pvs.patches[patch].insert(id) as u32;
                    // A mirror cell: the incident beam (cell, front patch of the pixel's line).
                    if let Some(c) = layout.decode(id) {
                        let mirror = &scene.mirrors[c.mirror as usize];
                        let ray = ray.unwrap_or_else(|| frustum.pixel_ray(x, y));
                        if let Some(t) = mirror.plane.intersect_ray(ray.origin, ray.dir) {
                            if let Some(front) = layout.exit_patch(mirror, ray.origin + ray.dir * t, ray.origin) {
                                added += pvs.beams[patch].insert(layout.beam_code(c, front)) as u32;
                            }
                        }
                    }
                };
                for (p, &id) in img.iter().enumerate().filter(|(_, &id)| id != 0) {
                    record(p as u32, id, None);
                }
                for sub in refine(world, layout, NO_MIRROR, frustum, img, params.refine_rays) {
                    record(sub.pixel, sub.id, Some(sub.ray));
                }
                faces[f].record(added);
                pvs.renders += 1;
            }
            pvs.samples += 1;
        }
    }
    Ok(CellBake { pvs, rejected_eyes: eye_points.rejected })
}
