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

/// Consecutive chunks per culling group: a group's box is tested first, so a frame tests each
/// chunk only where its group straddles a plane (a frustum keeps or drops most groups whole).
pub const CHUNK_GROUP: usize = 32;

/// The boxes of `chunks`' groups of [`CHUNK_GROUP`] (group g: chunks `g·CHUNK_GROUP..`).
pub fn group_bounds(chunks: &[Chunk]) -> Vec<Aabb> {
    chunks
        .chunks(CHUNK_GROUP)
        .map(|group| {
            let mut b = Aabb::EMPTY;
            for c in group.iter().filter(|c| c.index_count > 0) {
                b.grow(c.bounds.min);
                b.grow(c.bounds.max);
            }
            b
        })
        .collect()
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

/// [`runs_inside`] for the chunks `ids` (ascending) of `chunks`, with the group boxes of
/// [`group_bounds`]: a chunk of a group wholly inside is kept and one of a group wholly
/// outside dropped without a test of its own. The same chunks as `runs_inside` keeps, or more
/// only where a group is inside and a chunk is not: never, as a chunk lies inside its group.
pub fn runs_inside_grouped(
    chunks: &[Chunk],
    groups: &[Aabb],
    ids: impl IntoIterator<Item = u32>,
    planes: &[[f64; 4]],
) -> (Vec<IndexRun>, u64) {
    let mut sides: Vec<Option<Side>> = vec![None; groups.len()];
    let mut out: Vec<IndexRun> = Vec::new();
    let mut polygons = 0u64;
    for id in ids {
        let Some(c) = chunks.get(id as usize) else { continue };
        let g = id as usize / CHUNK_GROUP;
        let group_side = *sides[g].get_or_insert_with(|| side(planes, &groups[g]));
        let keep = match group_side {
            Side::Outside => false,
            Side::Inside => c.index_count > 0,
            Side::Straddles => c.index_count > 0 && !box_outside(planes, &c.bounds),
        };
        if !keep {
            continue;
        }
        polygons += c.polygons as u64;
        match out.last_mut() {
            Some(r) if r.first + r.count == c.first_index && r.mirror == c.mirror => r.count += c.index_count,
            _ => out.push(IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror }),
        }
    }
    (out, polygons)
}

/// Every chunk's id whose group is not wholly outside `planes`: the whole scene's candidates,
/// skipping the groups a frustum drops without visiting their chunks.
pub fn ids_in_groups<'a>(
    groups: &'a [Aabb],
    chunk_count: usize,
    planes: &'a [[f64; 4]],
) -> impl Iterator<Item = u32> + 'a {
    groups.iter().enumerate().filter(move |(_, b)| side(planes, b) != Side::Outside).flat_map(move |(g, _)| {
        let start = g * CHUNK_GROUP;
        (start..(start + CHUNK_GROUP).min(chunk_count)).map(|k| k as u32)
    })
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
        match out.last_mut() {
            Some(r) if r.first + r.count == c.first_index && r.mirror == c.mirror => r.count += c.index_count,
            _ => out.push(IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror }),
        }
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
        let groups = group_bounds(&chunks);
        assert_eq!(groups.len(), 200usize.div_ceil(CHUNK_GROUP));
        let plain = runs_inside(&chunks, &planes);
        let all = ids_in_groups(&groups, chunks.len(), &planes);
        assert_eq!(runs_inside_grouped(&chunks, &groups, all, &planes), plain);
        assert!(!plain.0.is_empty() && plain.1 < 200 - 200 / 37, "the frustum keeps some, not all: {plain:?}");
        // A subset, as a visible set gives it.
        let subset: Vec<u32> = (0..200).filter(|k| k % 3 != 0).collect();
        let expected = runs_inside(subset.iter().map(|&k| &chunks[k as usize]), &planes);
        assert_eq!(runs_inside_grouped(&chunks, &groups, subset.iter().copied(), &planes), expected);
    }

    #[test]
    fn chunk_over_bounds_its_own_indices_only() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(9.0)];
        let c = Chunk::over(&[0, 1, 2, 3, 3, 3], 0, 3, |i| positions[i as usize]);
        assert_eq!(c.bounds.max, Vec3::new(1.0, 1.0, 0.0));
    }
}
