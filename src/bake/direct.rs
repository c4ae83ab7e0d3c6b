//! Map F (docs/METHOD.md §2): per view cell and face patch, the union over sampled eye points of
//! the polygons seen through the patch. One off-axis ID render per face per eye point; pixel
//! block (i, j) of a face image is patch (i, j) whatever the eye.

use glam::{Vec2, Vec3};
use roaring::RoaringBitmap;

use super::convergence::Convergence;
use super::global::{GlobalSets, RaySample};
use super::refine::refine;
use super::source::IdSource;
use crate::error::Result;
use crate::geometry::{OffAxisFrustum, Ray};
use crate::pvs::cells::{texel_patch, CellGrid, FACES};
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

/// Where eye point `k` samples each ID texel, as an offset from the texel's centre in texels:
/// the R2 sequence (Roberts 2018; low-discrepancy in 2-D and unrelated to the eye points' Halton
/// bases) with a seeded shift, so the eye points of a cell together cover every texel evenly.
/// Zero when `params.jitter` is off.
pub fn texel_jitter(params: &BakeParams, stream: u64, k: u32) -> Vec2 {
    if !params.jitter {
        return Vec2::ZERO;
    }
    const A: Vec2 = Vec2::new(0.754_877_7, 0.569_840_3);
    let mut rng = Rng::for_stream(params.seed ^ 0x6a69_7474_6572, stream);
    let shift = Vec2::new(rng.next_f32(), rng.next_f32());
    // Wrapped with f64 steps so that k·A keeps its fraction for any k; kept below 0.5.
    let u =
        (Vec2::new(((k as f64 * A.x as f64).fract()) as f32, ((k as f64 * A.y as f64).fract()) as f32) + shift).fract();
    (u - 0.5).clamp(Vec2::splat(-0.5), Vec2::splat(0.499_99))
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

/// Where one render of a cell's face went: the face, the frustum and the texels that count.
struct FaceRender {
    face: usize,
    frustum: OffAxisFrustum,
    mask: Option<Vec<bool>>,
}

/// Calls `visit` with one texel of each texel block (s × s texels each, of a res × res image)
/// that texel (x, y) touches across a block border: where patch-border dilation
/// ([`BakeParams::dilate`]) also records what the texel shows. Nothing for an inner texel.
pub(super) fn across_block_borders(x: u32, y: u32, s: u32, res: u32, mut visit: impl FnMut(u32, u32)) {
    let steps = |c: u32| {
        let before = (c % s == 0 && c > 0).then(|| c - 1);
        let after = (c % s == s - 1 && c + 1 < res).then_some(c + 1);
        [Some(c), before, after]
    };
    for ny in steps(y).into_iter().flatten() {
        for nx in steps(x).into_iter().flatten() {
            if (nx, ny) != (x, y) {
                visit(nx, ny);
            }
        }
    }
}

/// Records what `img` (the render `r`) and its refinement rays show into the cell's sets, and
/// counts the new entries per patch in `added`.
#[allow(clippy::too_many_arguments)]
fn record_render(
    world: &World,
    layout: &MirrorLayout,
    params: &BakeParams,
    pvs: &mut CellPvs,
    added: &mut [u32],
    r: &FaceRender,
    img: &[u32],
    global: Option<&mut Global<'_>>,
) {
    let scene = &world.scene;
    let res = params.face_res;
    let s = res / params.face_grid;
    // `ray`: the refinement ray that saw `id`; None for the texel's own, built only where a
    // mirror cell needs its beam.
    let mut record = |p: u32, id: u32, ray: Option<Ray>| {
        let (x, y) = (p % res, p / res);
        let ray = || ray.unwrap_or_else(|| r.frustum.pixel_ray(x, y));
        let patch = texel_patch(params, r.face, x, y);
        added[patch] += pvs.record(scene, layout, patch, id, ray);
        if params.dilate {
            across_block_borders(x, y, s, res, |nx, ny| {
                let q = texel_patch(params, r.face, nx, ny);
                added[q] += pvs.record(scene, layout, q, id, ray);
            });
        }
    };
    for (p, &id) in img.iter().enumerate().filter(|(_, &id)| id != 0) {
        record(p as u32, id, None);
    }
    let subs = refine(world, layout, NO_MIRROR, &r.frustum, img, r.mask.as_deref(), params.refine_rays);
    for sub in &subs {
        record(sub.pixel, sub.id, Some(sub.ray));
    }
    pvs.renders += 1;
    if let Some(g) = global {
        let sample = |ray: Ray, id: u32| RaySample { ray, tmin: r.frustum.near_t(&ray), id };
        // One texel ray in GLOBAL_STRIDE, other ones per render (seeded by the render count).
        let salt = (pvs.renders as u64) << 24;
        let samples: Vec<RaySample> = img
            .iter()
            .enumerate()
            .filter(|(p, &id)| id != 0 && super::global::sampled(*p as u64 ^ salt))
            .map(|(p, &id)| sample(r.frustum.pixel_ray(p as u32 % res, p as u32 / res), id))
            // Every refinement ray: they are what finds sub-texel polygons (striding them too
            // cost the kitchen 2.7× its PVS pixel error for 20 % of the bake).
            .chain(subs.iter().map(|s| sample(s.ray, s.id)))
            .collect();
        super::global::record(world, layout, g.grid, params, g.cell, &samples, g.sets);
    }
}

/// Where a cell's rays are recorded for the other cells they cross (global sampling).
pub struct Global<'a> {
    pub grid: &'a CellGrid,
    pub cell: usize,
    pub sets: &'a mut GlobalSets,
}

/// The texels of a face whose patch `on` marks (`on`: the face's g × g patches, row-major);
/// None where every patch is on.
fn face_mask(params: &BakeParams, on: &[bool]) -> Option<Vec<bool>> {
    let res = params.face_res;
    (!on.iter().all(|&a| a)).then(|| (0..res * res).map(|p| on[texel_patch(params, 0, p % res, p / res)]).collect())
}

/// Bakes F for one cell with `source`; eye points are drawn in batches, those inside solid
/// geometry replaced by the next point of the sequence. With `global` (the bake's
/// `params.global_sampling`), the cell's rays are also recorded for every other cell they cross
/// (docs/METHOD.md §8).
pub fn bake_cell(
    source: &mut dyn IdSource,
    world: &World,
    layout: &MirrorLayout,
    grid: &CellGrid,
    cell: usize,
    params: &BakeParams,
    mut global: Option<&mut GlobalSets>,
) -> Result<CellBake> {
    let scene = &world.scene;
    let near = scene.near;
    let g = params.face_grid;
    let vbox = grid.view_box(cell, params.box_scale);
    let mut eye_points = EyePoints::new(world, grid, cell, params);
    let beams_wanted = !scene.mirrors.is_empty();
    let mut pvs = CellPvs {
        samples: 0,
        renders: 0,
        patches: vec![RoaringBitmap::new(); params.patches_per_cell()],
        beams: vec![RoaringBitmap::new(); if beams_wanted { params.patches_per_cell() } else { 0 }],
    };
    let frustum = |eye: Vec3, f: usize, jitter: Vec2| {
        let (width, height) = (params.face_res, params.face_res);
        let mut fr = OffAxisFrustum { eye, rect: FACES[f].rect(&vbox), width, height, near: 0.0, jitter };
        fr.near = near.min(fr.plane_distance() * 0.5);
        fr
    };
    // Convergence is judged per face, or per patch with `params.patch_convergence`: then a
    // converged patch's texels are no longer sampled (the ray source traces none of them), and
    // a face is rendered while any of its patches is not.
    let per_patch = (g * g) as usize;
    // One convergence window per patch or per face: a patch follows window p / per_unit.
    let per_unit = if params.patch_convergence { 1 } else { per_patch };
    let mut windows: Vec<Convergence> =
        (0..params.patches_per_cell() / per_unit).map(|_| Convergence::new(params)).collect();
    let per_batch = (super::source::RENDERS_PER_CALL / 6).max(1) as u32;
    let max_samples = params.cell_max_samples(grid.cell_count());
    while pvs.samples < max_samples {
        let warm = pvs.samples < params.min_samples;
        let patch_active: Vec<bool> =
            (0..params.patches_per_cell()).map(|p| warm || !windows[p / per_unit].converged()).collect();
        let active: Vec<usize> =
            (0..6).filter(|&f| patch_active[f * per_patch..(f + 1) * per_patch].iter().any(|&a| a)).collect();
        if active.is_empty() {
            break;
        }
        // Per active face, the texels of its active patches.
        let masks: Vec<Option<Vec<bool>>> =
            active.iter().map(|&f| face_mask(params, &patch_active[f * per_patch..(f + 1) * per_patch])).collect();
        let n = per_batch.min(max_samples - pvs.samples);
        let eyes: Vec<Vec3> = eye_points.by_ref().take(n as usize).collect();
        if eyes.is_empty() {
            break;
        }
        let mut renders = Vec::new();
        for (i, &eye) in eyes.iter().enumerate() {
            let jitter = texel_jitter(params, cell as u64, pvs.samples + i as u32);
            for (&f, mask) in active.iter().zip(&masks) {
                renders.push(FaceRender { face: f, frustum: frustum(eye, f, jitter), mask: mask.clone() });
            }
        }
        let images = render(source, &renders)?;
        for (chunk, rs) in images.chunks(active.len()).zip(renders.chunks(active.len())) {
            let mut added = vec![0u32; params.patches_per_cell()];
            for (img, r) in chunk.iter().zip(rs) {
                let mut g = global.as_deref_mut().map(|sets| Global { grid, cell, sets });
                record_render(world, layout, params, &mut pvs, &mut added, r, img, g.as_mut());
            }
            for (w, conv) in windows.iter_mut().enumerate() {
                if patch_active[w * per_unit] {
                    conv.record(added[w * per_unit..(w + 1) * per_unit].iter().sum());
                }
            }
            pvs.samples += 1;
        }
    }
    // Line samples: origins all over the cell's free space, not only its eye points.
    let lines = super::lines::sample_cell(world, layout, grid, cell, params, &mut pvs);
    if let Some(sets) = global {
        super::global::record(world, layout, grid, params, cell, &lines, sets);
    }
    Ok(CellBake { pvs, rejected_eyes: eye_points.rejected })
}

/// Renders `renders` with `source`, masks applied.
fn render(source: &mut dyn IdSource, renders: &[FaceRender]) -> Result<Vec<Vec<u32>>> {
    let frusta: Vec<OffAxisFrustum> = renders.iter().map(|r| r.frustum).collect();
    let masks: Vec<Option<Vec<bool>>> = renders.iter().map(|r| r.mask.clone()).collect();
    source.render_batch_masked(&frusta, &masks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texel_jitter_stays_in_the_texel_and_covers_it() {
        let mut p = BakeParams::preset(crate::pvs::Preset::Accurate, [1, 1, 1], 1, 1, 1);
        assert!(p.jitter, "the default preset jitters");
        let points: Vec<Vec2> = (0..64).map(|k| texel_jitter(&p, 3, k)).collect();
        assert!(points.iter().all(|j| j.x >= -0.5 && j.x < 0.5 && j.y >= -0.5 && j.y < 0.5));
        // Every one of the texel's 4 × 4 sub-squares holds one of the 64 points.
        let mut hit = [false; 16];
        for j in &points {
            hit[((j.y + 0.5) * 4.0) as usize * 4 + ((j.x + 0.5) * 4.0) as usize] = true;
        }
        assert!(hit.iter().all(|&h| h), "{hit:?}");
        // Seeded: the same stream gives the same points, another stream other ones.
        assert_eq!(points, (0..64).map(|k| texel_jitter(&p, 3, k)).collect::<Vec<_>>());
        assert_ne!(points[0], texel_jitter(&p, 4, 0));
        p.jitter = false;
        assert_eq!(texel_jitter(&p, 3, 5), Vec2::ZERO);
    }
}
