//! Triangle chunks with bounds, and the index runs a frustum keeps: the one culling mechanism of
//! the raster frame (`upload`, `frame`: a chunk per cluster) and the bake's ID pass (`id_pass`).

use glam::Vec3;

use crate::geometry::{box_corner_distance, Aabb};

/// A run of consecutive triangles (of consecutive polygons) with its bounds.
#[derive(Clone, Copy, Debug)]
pub struct Chunk {
    pub first_index: u32,
    pub index_count: u32,
    pub bounds: Aabb,
    /// Polygons whose first triangle is in this chunk (so chunk sums count each polygon once).
    pub polygons: u32,
    /// The mirror whose polygons the chunk holds (a chunk holds one mirror's or none).
    pub mirror: Option<usize>,
}

impl Chunk {
    /// The chunk of `indices[first_index..first_index + index_count]`, bounded over the
    /// positions its indices name.
    pub fn over(indices: &[u32], first_index: u32, index_count: u32, position: impl Fn(u32) -> Vec3) -> Chunk {
        let mut bounds = Aabb::EMPTY;
        for &i in &indices[first_index as usize..(first_index + index_count) as usize] {
            bounds.grow(position(i));
        }
        Chunk { first_index, index_count, bounds, polygons: 0, mirror: None }
    }
}

/// A run of indices to draw, and the mirror whose polygons it holds (if it holds one's).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IndexRun {
    pub first: u32,
    pub count: u32,
    pub mirror: Option<usize>,
}

/// Appends `run` to `runs`, merged into the last run where it continues it with the same mirror.
pub fn push_merged(runs: &mut Vec<IndexRun>, run: IndexRun) {
    match runs.last_mut() {
        Some(r) if r.first + r.count == run.first && r.mirror == run.mirror => r.count += run.count,
        _ => runs.push(run),
    }
}

/// Chunks per culling group: a group's box is tested first, so a frame tests each chunk only
/// where its group straddles a plane (a frustum keeps or drops most groups whole).
pub const CHUNK_GROUP: usize = 32;

/// Culling groups: chunk k is in group k / [`CHUNK_GROUP`] (clusters are id runs, and an
/// object's neighbouring runs lie together; Morton-ordered groups were measured no faster).
#[derive(Clone, Debug, Default)]
pub struct ChunkGroups {
    /// Each group's box, over its chunks that draw something.
    pub bounds: Vec<Aabb>,
    /// Each group's chunks already merged into runs (`runs[run_ends[g - 1]..run_ends[g]]`), and
    /// the polygons they hold: a group wholly inside and wholly in the set is appended as these,
    /// with no work per chunk.
    runs: Vec<IndexRun>,
    run_ends: Vec<u32>,
    polygons: Vec<u64>,
}

impl ChunkGroups {
    pub fn of(chunks: &[Chunk]) -> ChunkGroups {
        let mut groups = ChunkGroups::default();
        for group in chunks.chunks(CHUNK_GROUP) {
            let mut b = Aabb::EMPTY;
            let mut polygons = 0;
            let mut runs = Vec::new();
            for c in group.iter().filter(|c| c.index_count > 0) {
                b.grow(c.bounds.min);
                b.grow(c.bounds.max);
                polygons += c.polygons as u64;
                push_merged(&mut runs, IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror });
            }
            groups.bounds.push(b);
            groups.polygons.push(polygons);
            groups.runs.append(&mut runs);
            groups.run_ends.push(groups.runs.len() as u32);
        }
        groups
    }

    /// Group `g`'s merged runs.
    fn runs_of(&self, g: usize) -> &[IndexRun] {
        let start = if g == 0 { 0 } else { self.run_ends[g - 1] as usize };
        &self.runs[start..self.run_ends[g] as usize]
    }

    /// Appends group `g`'s runs to `out` (the first merged into `out`'s last); its polygons.
    fn append_whole(&self, g: usize, out: &mut Vec<IndexRun>) -> u64 {
        let runs = self.runs_of(g);
        if let Some((&first, rest)) = runs.split_first() {
            push_merged(out, first);
            out.extend_from_slice(rest);
        }
        self.polygons[g]
    }
}

/// Where a box lies against a set of planes; where it straddles, which planes it crosses (bit
/// i for plane i): a box inside it is inside every other plane, so its test skips them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Outside,
    Inside,
    Straddles(u32),
}

#[inline]
fn side(planes: &[[f64; 4]], b: &Aabb) -> Side {
    debug_assert!(planes.len() <= 32, "a plane mask holds 32 planes");
    if b.is_empty() {
        return Side::Outside;
    }
    let mut crossed = 0u32;
    for (i, p) in planes.iter().enumerate() {
        if box_corner_distance(p, b, true) < 0.0 {
            return Side::Outside;
        }
        if box_corner_distance(p, b, false) < 0.0 {
            crossed |= 1 << i;
        }
    }
    if crossed == 0 {
        Side::Inside
    } else {
        Side::Straddles(crossed)
    }
}

/// Whether `b` is wholly outside one of the planes in `mask` (see [`Side::Straddles`]).
fn outside_of(planes: &[[f64; 4]], mask: u32, b: &Aabb) -> bool {
    let mut bits = mask;
    while bits != 0 {
        let p = &planes[bits.trailing_zeros() as usize];
        bits &= bits - 1;
        if box_corner_distance(p, b, true) < 0.0 {
            return true;
        }
    }
    false
}

/// The chunks of one culling group that a walk is given: all of them, or the set's ids in it.
#[derive(Clone)]
enum Given<'a> {
    All(std::ops::Range<u32>),
    Ids(&'a [u32]),
}

/// `ids` (ascending) cut into the runs that fall in one culling group each, with the group.
fn group_slices(ids: &[u32]) -> impl Iterator<Item = (usize, &[u32])> {
    debug_assert!(ids.windows(2).all(|w| w[0] < w[1]), "ids ascending");
    let mut rest = ids;
    std::iter::from_fn(move || {
        let g = *rest.first()? as usize / CHUNK_GROUP;
        let n = rest.iter().take(CHUNK_GROUP).take_while(|&&id| id as usize / CHUNK_GROUP == g).count();
        let (in_group, after) = rest.split_at(n);
        rest = after;
        Some((g, in_group))
    })
}

/// Walks `ids` (ascending; every chunk where `None`) group by group: `visit(side, given)` for
/// each group holding one of them and not wholly outside `planes`, with the group's side
/// (tested once).
#[inline(always)]
fn walk_groups<'a>(
    chunks: &[Chunk],
    groups: &ChunkGroups,
    ids: Option<&'a [u32]>,
    planes: &[[f64; 4]],
    mut visit: impl FnMut(Side, Given<'a>),
) {
    let members = |g: usize| (g * CHUNK_GROUP) as u32..((g + 1) * CHUNK_GROUP).min(chunks.len()) as u32;
    match ids {
        None => {
            for (g, bounds) in groups.bounds.iter().enumerate() {
                let side = side(planes, bounds);
                if side != Side::Outside {
                    visit(side, Given::All(members(g)));
                }
            }
        }
        Some(ids) => {
            for (g, in_group) in group_slices(ids) {
                let Some(bounds) = groups.bounds.get(g) else { break };
                let side = side(planes, bounds);
                if side != Side::Outside {
                    visit(side, Given::Ids(in_group));
                }
            }
        }
    }
}

/// Whether chunk `c` of a group on `side` is drawn: it holds triangles and, where its group
/// straddles, is not outside the planes the group crosses.
#[inline]
fn kept(planes: &[[f64; 4]], side: Side, c: &Chunk) -> bool {
    c.index_count > 0
        && match side {
            Side::Straddles(mask) => !outside_of(planes, mask, &c.bounds),
            _ => true,
        }
}

/// Appends to `out` the ids of the chunks `ids` (ascending; all of them where `None`) of
/// `chunks` that hold triangles and are not wholly outside `planes`, with their culling
/// `groups`; returns the indices they hold. A chunk of a group wholly inside is kept and one of a
/// group wholly outside dropped without a test of its own — the same chunks a box test per chunk
/// keeps, as a chunk lies inside its group's box. Work per chunk given is a table look-up where
/// its group decides it; one loop per group, no call per chunk (a callback per chunk took half
/// as long again: benches/walk.rs, `overlay-occlusion-candidates`).
pub fn chunk_ids_inside_grouped(
    chunks: &[Chunk],
    groups: &ChunkGroups,
    ids: Option<&[u32]>,
    planes: &[[f64; 4]],
    out: &mut Vec<u32>,
) -> u64 {
    let mut indices = 0u64;
    walk_groups(chunks, groups, ids, planes, |side, given| match given {
        Given::All(range) => {
            for (c, id) in chunks[range.start as usize..range.end as usize].iter().zip(range) {
                if kept(planes, side, c) {
                    out.push(id);
                    indices += c.index_count as u64;
                }
            }
        }
        Given::Ids(given) => {
            for &id in given {
                if let Some(c) = chunks.get(id as usize).filter(|c| kept(planes, side, c)) {
                    out.push(id);
                    indices += c.index_count as u64;
                }
            }
        }
    });
    indices
}

/// The chunks [`chunk_ids_inside_grouped`] keeps, merged into runs of consecutive indices of one
/// mirror or none ([`push_merged`]) and appended to `out`; the polygons they hold. A group wholly inside whose chunks are all given (every group, for
/// `None`) is appended as its merged runs: the work is per group there, per chunk only where a
/// group straddles a plane or the set holds part of it. `ids` ascending.
pub fn runs_inside_grouped(
    chunks: &[Chunk],
    groups: &ChunkGroups,
    ids: Option<&[u32]>,
    planes: &[[f64; 4]],
    out: &mut Vec<IndexRun>,
) -> u64 {
    let mut polygons = 0u64;
    let push = |c: &Chunk, out: &mut Vec<IndexRun>, polygons: &mut u64| {
        *polygons += c.polygons as u64;
        push_merged(out, IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror });
    };
    let members = |g: usize| g * CHUNK_GROUP..((g + 1) * CHUNK_GROUP).min(chunks.len());
    match ids {
        None => {
            for g in 0..groups.bounds.len() {
                match side(planes, &groups.bounds[g]) {
                    Side::Outside => {}
                    Side::Inside => polygons += groups.append_whole(g, out),
                    Side::Straddles(mask) => {
                        for c in &chunks[members(g)] {
                            if c.index_count > 0 && !outside_of(planes, mask, &c.bounds) {
                                push(c, out, &mut polygons);
                            }
                        }
                    }
                }
            }
        }
        Some(ids) => {
            for (g, in_group) in group_slices(ids) {
                let Some(bounds) = groups.bounds.get(g) else { break };
                let side = side(planes, bounds);
                if side == Side::Outside {
                    continue;
                }
                // Ascending and distinct: as many ids as members, ending at the last one, are all of them.
                let whole = in_group.len() == members(g).len()
                    && in_group.last().is_some_and(|&last| last as usize + 1 == members(g).end);
                if side == Side::Inside && whole {
                    polygons += groups.append_whole(g, out);
                    continue;
                }
                for c in in_group.iter().filter_map(|&id| chunks.get(id as usize)) {
                    let inside = match side {
                        Side::Straddles(mask) => !outside_of(planes, mask, &c.bounds),
                        _ => true,
                    };
                    if c.index_count > 0 && inside {
                        push(c, out, &mut polygons);
                    }
                }
            }
        }
    }
    polygons
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{box_outside, frustum_planes, Camera};

    /// The reference the grouped walks must match: the chunks not wholly outside `planes` by a
    /// box test per chunk, merged into runs of one mirror or none; and the polygons they hold.
    fn runs_inside<'c>(chunks: impl IntoIterator<Item = &'c Chunk>, planes: &[[f64; 4]]) -> (Vec<IndexRun>, u64) {
        let mut out: Vec<IndexRun> = Vec::new();
        let mut polygons = 0u64;
        for c in chunks {
            if c.index_count == 0 || box_outside(planes, &c.bounds) {
                continue;
            }
            polygons += c.polygons as u64;
            push_merged(&mut out, IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror });
        }
        (out, polygons)
    }

    #[test]
    fn a_box_touching_a_plane_is_kept_as_box_outside_keeps_it() {
        // Keep x >= 0 and x <= 1: boxes whose far corner lies exactly on a plane are on it, not
        // beyond it (a conservative cull keeps them), and a box on the inner side of both is in.
        let planes = [[1.0, 0.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 1.0]];
        let touching_low = Aabb { min: Vec3::new(-1.0, 0.0, 0.0), max: Vec3::new(0.0, 1.0, 1.0) };
        let touching_high = Aabb { min: Vec3::new(1.0, 0.0, 0.0), max: Vec3::new(2.0, 1.0, 1.0) };
        let beyond = Aabb { min: Vec3::new(-2.0, 0.0, 0.0), max: Vec3::new(-0.5, 1.0, 1.0) };
        let inside = Aabb { min: Vec3::new(0.0, 0.0, 0.0), max: Vec3::new(1.0, 1.0, 1.0) };
        assert_eq!(side(&planes, &touching_low), Side::Straddles(0b01));
        assert_eq!(side(&planes, &touching_high), Side::Straddles(0b10));
        assert_eq!(side(&planes, &beyond), Side::Outside);
        assert_eq!(side(&planes, &inside), Side::Inside, "a box reaching a plane from inside is inside");
        for b in [touching_low, touching_high, beyond, inside] {
            assert_eq!(side(&planes, &b) == Side::Outside, box_outside(&planes, &b), "{b:?}");
            // The masked test agrees over both planes, and skips the planes its mask leaves out.
            assert_eq!(outside_of(&planes, 0b11, &b), box_outside(&planes, &b), "{b:?}");
        }
        assert!(!outside_of(&planes, 0b10, &beyond), "plane 0, which it is beyond, is not in the mask");
    }

    fn chunk(first: u32, x: f32, mirror: Option<usize>) -> Chunk {
        let bounds = Aabb::from_points(&[Vec3::new(x, -0.1, -2.1), Vec3::new(x + 0.1, 0.1, -1.9)]);
        Chunk { first_index: first, index_count: 3, bounds, polygons: 1, mirror }
    }

    #[test]
    fn runs_inside_merges_neighbours_and_drops_outside_chunks() {
        let camera =
            Camera { eye: Vec3::ZERO, target: -Vec3::Z, up: Vec3::Y, vfov_deg: 60.0, width: 64, height: 64, near: 0.1 };
        let planes = frustum_planes(&camera.view_projection_f64());
        // x = 50 is far outside the 60° cone at z = -2; a mirror chunk breaks the run.
        let chunks = [
            chunk(0, 0.0, None),
            chunk(3, 0.1, None),
            chunk(6, 50.0, None),
            chunk(9, 0.0, None),
            chunk(12, 0.0, Some(0)),
        ];
        let (runs, polygons) = runs_inside(&chunks, &planes);
        assert_eq!(
            runs,
            vec![
                IndexRun { first: 0, count: 6, mirror: None },
                IndexRun { first: 9, count: 3, mirror: None },
                IndexRun { first: 12, count: 3, mirror: Some(0) },
            ]
        );
        assert_eq!(polygons, 4);
    }

    #[test]
    fn grouped_culling_keeps_exactly_the_chunks_plain_culling_keeps() {
        let camera =
            Camera { eye: Vec3::ZERO, target: -Vec3::Z, up: Vec3::Y, vfov_deg: 60.0, width: 64, height: 64, near: 0.1 };
        let planes = frustum_planes(&camera.view_projection_f64());
        // 200 chunks along x at z = -2: some groups wholly inside, some outside, some across
        // the frustum's side planes; mirrors and empty chunks among them.
        let chunks: Vec<Chunk> = (0..200u32)
            .map(|k| {
                let mut c = chunk(3 * k, (k as f32 - 100.0) * 0.02, (k % 50 == 7).then_some(0));
                if k % 37 == 3 {
                    c.index_count = 0;
                }
                c
            })
            .collect();
        let groups = ChunkGroups::of(&chunks);
        assert_eq!(groups.bounds.len(), chunks.len().div_ceil(CHUNK_GROUP));
        for (k, c) in chunks.iter().enumerate().filter(|(_, c)| c.index_count > 0) {
            let b = groups.bounds[k / CHUNK_GROUP];
            assert!(b.min.cmple(c.bounds.min).all() && b.max.cmpge(c.bounds.max).all(), "chunk {k} inside its group");
        }
        let grouped = |ids: Option<&[u32]>| {
            let mut runs = vec![IndexRun { first: 9999, count: 3, mirror: None }];
            let polygons = runs_inside_grouped(&chunks, &groups, ids, &planes, &mut runs);
            assert_eq!(runs.remove(0), IndexRun { first: 9999, count: 3, mirror: None }, "appended after");
            (runs, polygons)
        };
        let plain = runs_inside(&chunks, &planes);
        assert_eq!(grouped(None), plain);
        assert!(!plain.0.is_empty() && plain.1 < 200 - 200 / 37, "the frustum keeps some, not all: {plain:?}");
        let sides: Vec<Side> = groups.bounds.iter().map(|b| side(&planes, b)).collect();
        assert!(sides.contains(&Side::Inside) && sides.contains(&Side::Outside));
        assert!(sides.iter().any(|s| matches!(s, Side::Straddles(_))));
        // Subsets, as a visible set gives them: every group partly held; whole groups (the
        // per-group path) beside partial ones; and ids past the table.
        let partial: Vec<u32> = (0..200).filter(|k| k % 3 != 0).collect();
        let whole_and_partial: Vec<u32> = (0..200).filter(|k| (k / 32) % 2 == 0 || k % 5 == 1).collect();
        let past_the_table: Vec<u32> = (150..260).collect();
        let kept_plainly = |ids: &mut dyn Iterator<Item = u32>| -> Vec<u32> {
            ids.filter(|&k| {
                chunks.get(k as usize).is_some_and(|c| c.index_count > 0 && !box_outside(&planes, &c.bounds))
            })
            .collect()
        };
        let kept_ids = |ids: Option<&[u32]>| {
            let mut out = vec![9999];
            let indices = chunk_ids_inside_grouped(&chunks, &groups, ids, &planes, &mut out);
            assert_eq!(out.remove(0), 9999, "appended after");
            assert_eq!(indices, out.iter().map(|&k| chunks[k as usize].index_count as u64).sum::<u64>());
            out
        };
        assert_eq!(kept_ids(None), kept_plainly(&mut (0..200)));
        for subset in [partial, whole_and_partial, past_the_table] {
            let expected = runs_inside(subset.iter().filter_map(|&k| chunks.get(k as usize)), &planes);
            assert_eq!(grouped(Some(&subset)), expected);
            assert_eq!(kept_ids(Some(&subset)), kept_plainly(&mut subset.iter().copied()));
        }
        // A short last group wholly inside, given as many ids as it has members but shifted
        // past the table: only those in it are drawn.
        let near: Vec<Chunk> = (0..40u32).map(|k| chunk(3 * k, (k as f32 - 20.0) * 0.01, None)).collect();
        let near_groups = ChunkGroups::of(&near);
        assert_eq!(side(&planes, &near_groups.bounds[1]), Side::Inside);
        let shifted: Vec<u32> = (36..44).collect();
        let mut runs = Vec::new();
        let polygons = runs_inside_grouped(&near, &near_groups, Some(&shifted), &planes, &mut runs);
        assert_eq!((runs, polygons), runs_inside(&near[36..], &planes));
    }

    #[test]
    fn chunk_over_bounds_its_own_indices_only() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(9.0)];
        let c = Chunk::over(&[0, 1, 2, 3, 3, 3], 0, 3, |i| positions[i as usize]);
        assert_eq!(c.bounds.max, Vec3::new(1.0, 1.0, 0.0));
    }
}
