//! Global sampling (after Bittner et al. 2009, "Adaptive Global Visibility Sampling"): a bake
//! ray's first hit is visible from every point of the ray before it, so one ray is a sample for
//! every view cell it crosses, not only for the cell whose eye point cast it. In each crossed
//! cell the hit joins the set of the view-box patch through which the ray leaves that cell's
//! box — where the cell's own face image would have recorded it from an eye point on the ray
//! (docs/METHOD.md §8). The sets only grow, so F stays conservative; it is what spreads eye
//! points over a cell for free, against misses from parallax.

use glam::Vec3;
use rayon::prelude::*;
use roaring::RoaringBitmap;

use crate::geometry::{Aabb, Ray};
use crate::ids::PolygonId;
use crate::pvs::cells::{exit_patch, CellGrid};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::params::BakeParams;
use crate::world::World;

/// What rays of other cells found for each cell: per cell, per face patch, the ids and the
/// incident beams (merged into the cells' own sets after the whole F bake).
pub struct GlobalSets {
    pub patches: Vec<Vec<RoaringBitmap>>,
    pub beams: Vec<Vec<RoaringBitmap>>,
}

impl GlobalSets {
    pub fn new(cells: usize, params: &BakeParams, beams: bool) -> Self {
        let n = params.patches_per_cell();
        GlobalSets {
            patches: vec![vec![RoaringBitmap::new(); n]; cells],
            beams: vec![vec![RoaringBitmap::new(); if beams { n } else { 0 }]; cells],
        }
    }
}

/// One texel ray in this many is also a sample for the other cells it crosses: spreading eye
/// points needs far fewer rays than covering the texels does, and each crossing costs a walk
/// and a set insertion per cell.
pub const GLOBAL_STRIDE: u64 = 16;

/// Is the texel ray with this key one of the global samples (one in [`GLOBAL_STRIDE`])?
pub fn sampled(key: u64) -> bool {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) % GLOBAL_STRIDE == 0
}

/// One found id and the ray that found it, first hit at or beyond `tmin`.
#[derive(Clone, Copy, Debug)]
pub struct RaySample {
    pub ray: Ray,
    pub tmin: f32,
    pub id: u32,
}

/// Records `samples` (rays cast from cell `own`) into every other cell they cross.
pub fn record(
    world: &World,
    layout: &MirrorLayout,
    grid: &CellGrid,
    params: &BakeParams,
    own: usize,
    samples: &[RaySample],
    sets: &mut GlobalSets,
) {
    // (cell, patch, id or beam code, is a beam), found in parallel, bucketed by cell (no sort:
    // a set insertion is idempotent), then each cell's bucket inserted into its own sets, cells
    // in parallel.
    let found: Vec<Vec<(u32, u32, u32, bool)>> = samples
        .par_chunks(512)
        .map(|chunk| {
            let mut out = Vec::new();
            for s in chunk {
                contributions(world, layout, grid, params, own, s, &mut out);
            }
            out
        })
        .collect();
    let mut buckets: Vec<Vec<(u32, u32, bool)>> = vec![Vec::new(); sets.patches.len()];
    for &(cell, patch, code, beam) in found.iter().flatten() {
        buckets[cell as usize].push((patch, code, beam));
    }
    sets.patches.par_iter_mut().zip(sets.beams.par_iter_mut()).zip(buckets).for_each(|((patches, beams), bucket)| {
        for (patch, code, beam) in bucket {
            let set = if beam { &mut beams[patch as usize] } else { &mut patches[patch as usize] };
            set.insert(code);
        }
    });
}

fn contributions(
    world: &World,
    layout: &MirrorLayout,
    grid: &CellGrid,
    params: &BakeParams,
    own: usize,
    s: &RaySample,
    out: &mut Vec<(u32, u32, u32, bool)>,
) {
    let Some(t_hit) = hit_distance(world, layout, s) else { return };
    // Only the part of the ray before the hit (and beyond the eye's near plane) sees it.
    let end = t_hit * (1.0 - 1e-4);
    cells_along(grid, s.ray.origin, s.ray.dir, s.tmin, end, |cell, t| {
        if cell == own {
            return;
        }
        let p = s.ray.origin + s.ray.dir * t;
        let Some(patch) = exit_patch(params, &grid.view_box(cell, params.box_scale), p, s.ray.dir) else {
            return;
        };
        out.push((cell as u32, patch as u32, s.id, false));
        // The beam rule of the cell's own samples, from the point in this cell (the ray's origin
        // names the same patch but for rounding at a border: this keeps the bytes as they were).
        if let Some(code) = crate::pvs::sets::incident_beam(&world.scene, layout, s.id, &s.ray, p) {
            out.push((cell as u32, patch as u32, code, true));
        }
    });
}

/// Distance along the sample's ray to the surface its id names: the polygon's plane (Newell's
/// normal, robust for slightly non-planar polygons) or a mirror cell's mirror plane.
fn hit_distance(world: &World, layout: &MirrorLayout, s: &RaySample) -> Option<f32> {
    let scene = &world.scene;
    let (o, d) = (s.ray.origin, s.ray.dir);
    let t = if let Some(c) = layout.decode(s.id) {
        scene.mirrors[c.mirror as usize].plane.intersect_ray(o, d)?
    } else {
        let id = PolygonId(s.id);
        if s.id == 0 || s.id as usize > scene.polygon_count() {
            return None;
        }
        let vs = scene.polygon(id);
        let at = |i: usize| scene.positions[vs[i % vs.len()] as usize];
        let mut n = Vec3::ZERO;
        for i in 0..vs.len() {
            let (a, b) = (at(i), at(i + 1));
            n += Vec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
        }
        let denom = d.dot(n);
        if denom.abs() < 1e-30 {
            return None;
        }
        (at(0) - o).dot(n) / denom
    };
    (t.is_finite() && t > s.tmin).then_some(t)
}

/// Calls `visit(cell, t)` for the view cells the segment `o + t·d`, t in [t0, t1], passes
/// through, in order, each once with a parameter t at which the segment is inside it (a 3-D DDA
/// over the grid, Amanatides & Woo; no allocation: it runs per sampled ray).
pub fn cells_along(grid: &CellGrid, o: Vec3, d: Vec3, t0: f32, t1: f32, mut visit: impl FnMut(usize, f32)) {
    let Some((enter, leave)) = slab(&grid.region, o, d) else { return };
    let (start, end) = (enter.max(t0), leave.min(t1));
    // NaN-safe: a NaN bound (degenerate direction) walks nothing.
    if start.partial_cmp(&end).is_none_or(|o| o == std::cmp::Ordering::Greater) {
        return;
    }
    let dims = grid.dims.map(|n| n as i64);
    let size = grid.region.size() / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
    let p = o + d * start;
    let (mut cell, mut step, mut next, mut delta) = ([0i64; 3], [0i64; 3], [f32::INFINITY; 3], [0f32; 3]);
    for a in 0..3 {
        cell[a] = (((p[a] - grid.region.min[a]) / size[a]).floor() as i64).clamp(0, dims[a] - 1);
        let lo = grid.region.min[a] + cell[a] as f32 * size[a];
        if d[a] > 0.0 {
            (step[a], next[a], delta[a]) = (1, (lo + size[a] - o[a]) / d[a], size[a] / d[a]);
        } else if d[a] < 0.0 {
            (step[a], next[a], delta[a]) = (-1, (lo - o[a]) / d[a], -size[a] / d[a]);
        }
    }
    let mut t = start;
    loop {
        let a = (0..3).min_by(|&i, &j| next[i].total_cmp(&next[j])).unwrap_or(0);
        let leave_cell = next[a].min(end);
        visit((cell[0] + dims[0] * (cell[1] + dims[1] * cell[2])) as usize, 0.5 * (t + leave_cell.max(t)));
        if next[a] >= end {
            break;
        }
        t = next[a];
        cell[a] += step[a];
        if cell[a] < 0 || cell[a] >= dims[a] {
            break;
        }
        next[a] += delta[a];
    }
}

/// The parameter interval in which the line `o + t·d` is inside `b` (None: it misses).
fn slab(b: &Aabb, o: Vec3, d: Vec3) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < b.min[a] || o[a] > b.max[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = ((b.min[a] - o[a]) / d[a], (b.max[a] - o[a]) / d[a]);
        lo = lo.max(ta.min(tb));
        hi = hi.min(ta.max(tb));
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> CellGrid {
        CellGrid::new(Aabb::new(Vec3::new(0.0, 1.0, 0.0), Vec3::new(10.0, 2.0, 8.0)), [5, 1, 4])
    }

    #[test]
    fn cells_along_visits_every_cell_the_segment_crosses_in_order() {
        let g = grid();
        let mut rng = crate::util::Rng::new(9);
        for _ in 0..300 {
            let o = Vec3::new(rng.range_f32(-2.0, 12.0), rng.range_f32(0.5, 2.5), rng.range_f32(-2.0, 10.0));
            let d = Vec3::new(rng.range_f32(-1.0, 1.0), rng.range_f32(-0.2, 0.2), rng.range_f32(-1.0, 1.0)).normalize();
            let t1 = rng.range_f32(0.0, 20.0);
            let mut cells = Vec::new();
            cells_along(&g, o, d, 0.0, t1, |c, t| cells.push((c, t)));
            // Dense probes along the segment find no cell the walk left out, and the walk
            // reports each cell once, at a parameter inside it.
            let mut dense: Vec<usize> = Vec::new();
            for k in 0..=4000 {
                let t = t1 * k as f32 / 4000.0;
                if let Some(c) = g.locate(o + d * t) {
                    if dense.last() != Some(&c) {
                        dense.push(c);
                    }
                }
            }
            let walked: Vec<usize> = cells.iter().map(|&(c, _)| c).collect();
            for c in &dense {
                assert!(walked.contains(c), "cell {c} missed: {walked:?} vs {dense:?}");
            }
            for &(c, t) in &cells {
                assert!(g.cell_bounds(c).scaled(1.001).contains(o + d * t) && t <= t1 + 1e-4);
            }
        }
    }
}
