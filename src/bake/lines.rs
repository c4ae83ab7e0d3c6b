//! Line sampling (after Wonka et al. 2006, "Guided Visibility Sampling": random sampling with
//! adaptive mutations in ray space; Bittner et al. 2009's ray mutations): rays from random
//! points of a view cell (or of a back half-box patch, for map G) through random points of
//! each face patch (or mirror cell), and, around every ray that finds what its set did not
//! hold, mutated rays whose target moves by up to half a patch. Eye points sample directions
//! densely from a few origins; these rays sample origins, which is what a polygon seen only from
//! one corner of a cell needs (a wall at a grazing angle, a gap between shelves:
//! docs/METHOD.md §8). The tracer casts them for either ID source, so both sources bake the
//! same line samples.

use glam::Vec3;
use rayon::prelude::*;

use super::global::RaySample;
use super::source::ray_id;
use crate::geometry::Ray;
use crate::ids::PolygonId;
use crate::pvs::cells::{exit_patch, patch_rect, CellGrid};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::params::BakeParams;
use crate::pvs::{CellPvs, MirrorPvs};
use crate::scene::{Scene, NO_MIRROR};
use crate::tracer::inside_solid;
use crate::tracer::region::beyond_plane_tmin;
use crate::util::Rng;
use crate::world::World;

/// Free origins drawn per view cell for its line samples (each tested with the free-space
/// test once, not per ray).
const ORIGINS: usize = 256;
/// Batches of [`ORIGINS`] candidates tried at most before the cell's free space counts as too
/// small.
const ORIGIN_TRIES: usize = 4;
/// Mutated rays per ray that found something new, and the rounds of mutations at most.
const MUTATIONS: u32 = 8;
const ROUNDS: u32 = 4;
/// How far a mutation moves a target, in patch (F) or mirror-cell (G) sides.
const REACH: f32 = 0.5;
/// Aimed rays per id a cell's sets hold after its eye points.
const AIMED: u32 = 4;

/// One line sample: its origin and a point it is aimed at (`group`: the back patch of the
/// origin, for map G; 0 for F).
#[derive(Clone, Copy, Debug)]
struct Line {
    origin: Vec3,
    target: Vec3,
    group: usize,
}

/// What a traced line found: the set it belongs to, the id and the ray (first hit at or beyond
/// `tmin`).
struct Found {
    set: usize,
    id: u32,
    ray: Ray,
    tmin: f32,
}

/// Traces `lines` and hands each hit to `insert` with a key unique within the call (round and
/// index); `insert` returns true where the hit was new to its set. Then mutates the lines that
/// found something new (targets moved by up to `reach` along each axis), round after round.
/// Deterministic: each round is traced in parallel and handed over in order, mutations seeded
/// by `stream`.
fn sample(
    mut lines: Vec<Line>,
    reach: f32,
    stream: u64,
    trace: impl Fn(&Line) -> Option<Found> + Sync,
    mut insert: impl FnMut(&Found, u64) -> bool,
) {
    let cap = lines.len().max(1);
    for round in 0..=ROUNDS {
        let found: Vec<Option<Found>> = lines.par_iter().map(&trace).collect();
        let mut fresh = Vec::new();
        for (k, (line, f)) in lines.iter().zip(found).enumerate() {
            if f.is_some_and(|f| insert(&f, (round as u64) << 40 ^ k as u64)) {
                fresh.push(*line);
            }
        }
        if round == ROUNDS || fresh.is_empty() {
            break;
        }
        // A round never grows beyond the first one's size.
        fresh.truncate(cap / MUTATIONS as usize + 1);
        let mut rng = Rng::for_stream(stream, round as u64 + 1);
        lines = fresh
            .iter()
            .flat_map(|l| {
                let moved: Vec<Vec3> = (0..MUTATIONS)
                    .map(|_| {
                        let d = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
                        l.target + d * reach
                    })
                    .collect();
                moved.into_iter().map(|target| Line { target, ..*l })
            })
            .collect();
    }
}

/// A uniform random point of a random fan triangle of polygon `id`.
fn point_on_polygon(scene: &Scene, id: PolygonId, rng: &mut Rng) -> Vec3 {
    let vs = scene.polygon(id);
    let p = |i: usize| scene.positions[vs[i] as usize];
    let k = 1 + rng.below((vs.len() - 2) as u32) as usize;
    let (mut a, mut b) = (rng.next_f32(), rng.next_f32());
    if a + b > 1.0 {
        (a, b) = (1.0 - a, 1.0 - b);
    }
    p(0) + (p(k) - p(0)) * a + (p(k + 1) - p(0)) * b
}

/// Up to [`ORIGINS`] points of cell `cell` in free space: a seeded uniform draw, tested in
/// batches of [`ORIGINS`] until enough are free or [`ORIGIN_TRIES`] batches are spent.
fn free_origins(world: &World, grid: &CellGrid, cell: usize, params: &BakeParams) -> Vec<Vec3> {
    let b = grid.cell_bounds(cell);
    let mut rng = Rng::for_stream(params.seed ^ 0x6c69_6e65, cell as u64);
    let mut free = Vec::with_capacity(ORIGINS);
    for _ in 0..ORIGIN_TRIES {
        let batch: Vec<Vec3> = (0..ORIGINS)
            .map(|_| {
                let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                b.min + b.size() * (u * 0.998 + 0.001)
            })
            .collect();
        let ok: Vec<bool> = batch.par_iter().map(|&p| !inside_solid(world, p)).collect();
        free.extend(batch.into_iter().zip(ok).filter(|(_, f)| *f).map(|(p, _)| p));
        if free.len() >= ORIGINS {
            break;
        }
    }
    free.truncate(ORIGINS);
    free
}

/// Line samples of view cell `cell` into its F sets (and incident beams): `params.line_rays`
/// rays per face patch from the cell's free origins, then their mutations. Returns what goes on
/// to the other cells (global sampling): every new find and one in
/// [`super::global::GLOBAL_STRIDE`] of the other hits.
pub fn sample_cell(
    world: &World,
    layout: &MirrorLayout,
    grid: &CellGrid,
    cell: usize,
    params: &BakeParams,
    pvs: &mut CellPvs,
) -> Vec<RaySample> {
    if params.line_rays == 0 {
        return Vec::new();
    }
    let origins = free_origins(world, grid, cell, params);
    if origins.is_empty() {
        return Vec::new();
    }
    let scene = &world.scene;
    let g = params.face_grid;
    let vbox = grid.view_box(cell, params.box_scale);
    let mut rng = Rng::for_stream(params.seed ^ 0x6c69_6e65_7366, cell as u64);
    let origin = |rng: &mut Rng| origins[rng.below(origins.len() as u32) as usize];
    // Uniform: every face patch, random points of it.
    let mut lines: Vec<Line> = Vec::with_capacity(params.patches_per_cell() * params.line_rays as usize);
    for patch in 0..params.patches_per_cell() as u32 {
        let rect = patch_rect(&vbox, g, patch);
        for _ in 0..params.line_rays {
            let o = origin(&mut rng);
            lines.push(Line { origin: o, target: rect.point_at(rng.next_f32(), rng.next_f32()), group: 0 });
        }
    }
    // Aimed: random points of everything the cell's sets hold so far (a mirror cell's
    // rectangle for its id), each from other origins: what is seen from part of the cell
    // through one patch is often seen through another from elsewhere.
    for id in &pvs.union() {
        for _ in 0..AIMED {
            let o = origin(&mut rng);
            let target = match layout.decode(id) {
                Some(c) => {
                    let n = layout.mirror_grid;
                    scene.mirrors[c.mirror as usize]
                        .rect
                        .sub_rect(c.i, c.j, n, n)
                        .point_at(rng.next_f32(), rng.next_f32())
                }
                None => point_on_polygon(scene, PolygonId(id), &mut rng),
            };
            lines.push(Line { origin: o, target, group: 0 });
        }
    }
    let trace = |l: &Line| {
        let dir = (l.target - l.origin).normalize_or_zero();
        if dir == Vec3::ZERO {
            return None;
        }
        let ray = Ray { origin: l.origin, dir };
        let id = ray_id(world, layout, NO_MIRROR, &ray, 0.0);
        let set = exit_patch(params, &vbox, l.origin, dir)?;
        (id != 0).then_some(Found { set, id, ray, tmin: 0.0 })
    };
    let stream = params.seed ^ (cell as u64) << 20 ^ 0x006d_7574;
    let mut spread = Vec::new();
    let insert = |f: &Found, key: u64| {
        let new = pvs.record(scene, layout, f.set, f.id, || f.ray) > 0;
        if new || super::global::sampled(stream ^ key) {
            spread.push(RaySample { ray: f.ray, tmin: f.tmin, id: f.id });
        }
        new
    };
    let reach = REACH * vbox.size().max_element() / g as f32;
    sample(lines, reach, stream, trace, insert);
    spread
}

/// Line samples of mirror `m`'s map G: `params.line_rays` rays per (back patch, mirror cell)
/// from random points of the back patch through random points of the mirror cell, counted
/// beyond the mirror plane with the mirror left out, then their mutations. Returns the rays that
/// added an entry, with the index of its set in `out.sets` (so that each can be checked).
pub fn sample_mirror(
    world: &World,
    layout: &MirrorLayout,
    m: u32,
    params: &BakeParams,
    out: &mut MirrorPvs,
) -> Vec<(usize, RaySample)> {
    if params.line_rays == 0 {
        return Vec::new();
    }
    let mirror = &world.scene.mirrors[m as usize];
    let nq = layout.mirror_grid;
    let cells = layout.cells_per_mirror();
    let mut rng = Rng::for_stream(params.seed ^ 0x006c_696e_656d, m as u64);
    let mut lines = Vec::new();
    for p in 0..layout.patches_per_half_box() {
        let back = layout.back_patch_rect(mirror, p);
        for q in 0..cells {
            let cell = mirror.rect.sub_rect(q % nq, q / nq, nq, nq);
            for _ in 0..params.line_rays {
                let origin = back.point_at(rng.next_f32(), rng.next_f32());
                lines.push(Line { origin, target: cell.point_at(rng.next_f32(), rng.next_f32()), group: p as usize });
            }
        }
    }
    let trace = |l: &Line| {
        let dir = (l.target - l.origin).normalize_or_zero();
        let tmin = beyond_plane_tmin(world, &mirror.plane, l.origin, dir)?;
        // The mirror cell the ray passes through; none (a mutation's) outside the mirror.
        let crossing = l.origin + dir * mirror.plane.intersect_ray(l.origin, dir)?;
        let st = mirror.rect.param_of(crossing);
        if !(0.0..1.0).contains(&st.x) || !(0.0..1.0).contains(&st.y) {
            return None;
        }
        let c = layout.cell_at(mirror, m, crossing);
        let ray = Ray { origin: l.origin, dir };
        let id = ray_id(world, layout, m, &ray, tmin);
        let set = layout.g_set_index(l.group as u32, c.i, c.j);
        (id != 0).then_some(Found { set, id, ray, tmin })
    };
    let mut found = Vec::new();
    let insert = |f: &Found, _key: u64| {
        let new = out.sets[f.set].insert(f.id);
        if new {
            found.push((f.set, RaySample { ray: f.ray, tmin: f.tmin, id: f.id }));
        }
        new
    };
    let reach = REACH * mirror.rect.u.length().max(mirror.rect.v.length()) / nq as f32;
    sample(lines, reach, params.seed ^ (m as u64) << 20 ^ 0x6d75_746d, trace, insert);
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mutation rounds of `sample`, with a stand-in tracer: round 0 traces the lines given;
    /// each later round holds MUTATIONS lines per line of the round before that found something
    /// new (the first cap / MUTATIONS + 1 of them, in order), each from its parent's origin and
    /// group with the target moved by at most `reach` per axis; no more than ROUNDS rounds of
    /// mutations.
    #[test]
    fn mutations_follow_each_new_find_within_reach() {
        let lines: Vec<Line> = (0..64)
            .map(|k| Line {
                origin: Vec3::new(k as f32, 0.0, 0.0),
                target: Vec3::new((k as f32 - 31.5) * 0.1, 1.0, 2.0),
                group: k,
            })
            .collect();
        let reach = 0.05;
        // The tracer hands the line back through its "ray"; a hit is new where the target's x > 0.
        let trace =
            |l: &Line| Some(Found { set: l.group, id: 1, ray: Ray { origin: l.origin, dir: l.target }, tmin: 0.0 });
        let mut rounds: Vec<Vec<(Line, bool)>> = Vec::new();
        let insert = |f: &Found, key: u64| {
            let (round, k) = ((key >> 40) as usize, (key & 0xff_ffff) as usize);
            if rounds.len() <= round {
                rounds.push(Vec::new());
            }
            assert_eq!(rounds[round].len(), k, "handed over in order");
            let new = f.ray.dir.x > 0.0;
            rounds[round].push((Line { origin: f.ray.origin, target: f.ray.dir, group: f.set }, new));
            new
        };
        sample(lines.clone(), reach, 7, trace, insert);
        assert_eq!(rounds.len(), ROUNDS as usize + 1, "new finds in every round: every round of mutations runs");
        assert!(rounds[0].iter().map(|(l, _)| l.target).eq(lines.iter().map(|l| l.target)));
        let mut moved = 0;
        for r in 1..rounds.len() {
            let parents: Vec<Line> =
                rounds[r - 1].iter().filter(|(_, new)| *new).map(|(l, _)| *l).take(64 / 8 + 1).collect();
            assert_eq!(rounds[r].len(), parents.len() * MUTATIONS as usize, "round {r}");
            for (k, (child, _)) in rounds[r].iter().enumerate() {
                let parent = parents[k / MUTATIONS as usize];
                assert_eq!((child.origin, child.group), (parent.origin, parent.group), "round {r} line {k}");
                let d = (child.target - parent.target).abs().max_element();
                assert!(d <= reach * 1.0001, "round {r} line {k}: moved {d}");
                moved += (d > 0.0) as u32;
            }
        }
        assert!(moved > 0, "the mutations move their targets");
    }
}
