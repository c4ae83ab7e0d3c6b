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
    fn chunk_over_bounds_its_own_indices_only() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(9.0)];
        let c = Chunk::over(&[0, 1, 2, 3, 3, 3], 0, 3, |i| positions[i as usize]);
        assert_eq!(c.bounds.max, Vec3::new(1.0, 1.0, 0.0));
    }
}
