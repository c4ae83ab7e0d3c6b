//! Triangle chunks with bounds, and the index runs a frustum keeps: the one culling mechanism of
//! the raster frame (`upload`, `frame`: a chunk per cluster) and the bake's ID pass (`id_pass`).

use glam::Vec3;

use crate::geometry::{box_outside, Aabb};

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
}

impl ChunkGroups {
    pub fn of(chunks: &[Chunk]) -> ChunkGroups {
        let bounds = chunks
            .chunks(CHUNK_GROUP)
            .map(|group| {
                let mut b = Aabb::EMPTY;
                for c in group.iter().filter(|c| c.index_count > 0) {
                    b.grow(c.bounds.min);
                    b.grow(c.bounds.max);
                }
                b
            })
            .collect();
        ChunkGroups { bounds }
    }
}

/// Where a box lies against a set of planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Outside,
    Inside,
    Straddles,
}

fn side(planes: &[[f64; 4]], b: &Aabb) -> Side {
    if b.is_empty() || box_outside(planes, b) {
        return Side::Outside;
    }
    let inside = planes.iter().all(|p| {
        // The box corner least far along the plane normal.
        let c = Vec3::new(
            if p[0] >= 0.0 { b.min.x } else { b.max.x },
            if p[1] >= 0.0 { b.min.y } else { b.max.y },
            if p[2] >= 0.0 { b.min.z } else { b.max.z },
        );
        p[0] * c.x as f64 + p[1] * c.y as f64 + p[2] * c.z as f64 + p[3] >= 0.0
    });
    if inside {
        Side::Inside
    } else {
        Side::Straddles
    }
}

/// Calls `keep(id, chunk)` for each of the chunks `ids` (ascending; all of them where `None`)
/// of `chunks` that is not wholly outside `planes`, with their culling `groups`: a chunk of a
/// group wholly inside is kept and one of a group wholly outside dropped without a test of its
/// own — the same chunks a box test per chunk keeps, as a chunk lies inside its group's box.
/// Work per chunk given is a table look-up where its group decides it.
pub fn chunks_inside_grouped(
    chunks: &[Chunk],
    groups: &ChunkGroups,
    ids: Option<&[u32]>,
    planes: &[[f64; 4]],
    mut keep: impl FnMut(u32, &Chunk),
) {
    let mut sides: Vec<Option<Side>> = vec![None; groups.bounds.len()];
    let mut visit = |id: u32| {
        let Some(c) = chunks.get(id as usize).filter(|c| c.index_count > 0) else { return };
        let g = id as usize / CHUNK_GROUP;
        let inside = match *sides[g].get_or_insert_with(|| side(planes, &groups.bounds[g])) {
            Side::Outside => false,
            Side::Inside => true,
            Side::Straddles => !box_outside(planes, &c.bounds),
        };
        if inside {
            keep(id, c);
        }
    };
    match ids {
        Some(ids) => ids.iter().for_each(|&id| visit(id)),
        None => (0..chunks.len() as u32).for_each(visit),
    }
}

/// [`runs_inside`] for the chunks [`chunks_inside_grouped`] keeps.
pub fn runs_inside_grouped(
    chunks: &[Chunk],
    groups: &ChunkGroups,
    ids: Option<&[u32]>,
    planes: &[[f64; 4]],
) -> (Vec<IndexRun>, u64) {
    let mut out: Vec<IndexRun> = Vec::new();
    let mut polygons = 0u64;
    chunks_inside_grouped(chunks, groups, ids, planes, |_, c| {
        polygons += c.polygons as u64;
        push_merged(&mut out, IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror });
    });
    (out, polygons)
}

/// The chunks not wholly outside `planes` (a box test per chunk), merged into runs of
/// consecutive indices of one mirror or none; and the polygons they hold. Work in proportion to
/// the chunks given, never to their triangles.
pub fn runs_inside<'c>(chunks: impl IntoIterator<Item = &'c Chunk>, planes: &[[f64; 4]]) -> (Vec<IndexRun>, u64) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{frustum_planes, Camera};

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
        let plain = runs_inside(&chunks, &planes);
        assert_eq!(runs_inside_grouped(&chunks, &groups, None, &planes), plain);
        assert!(!plain.0.is_empty() && plain.1 < 200 - 200 / 37, "the frustum keeps some, not all: {plain:?}");
        // A subset, as a visible set gives it.
        let subset: Vec<u32> = (0..200).filter(|k| k % 3 != 0).collect();
        let expected = runs_inside(subset.iter().map(|&k| &chunks[k as usize]), &planes);
        assert_eq!(runs_inside_grouped(&chunks, &groups, Some(&subset), &planes), expected);
    }

    #[test]
    fn chunk_over_bounds_its_own_indices_only() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(9.0)];
        let c = Chunk::over(&[0, 1, 2, 3, 3, 3], 0, 3, |i| positions[i as usize]);
        assert_eq!(c.bounds.max, Vec3::new(1.0, 1.0, 0.0));
    }
}
