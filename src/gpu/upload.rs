//! The scene on the GPU, uploaded once: the diffuse-shading mesh (position, diffuse, polygon id,
//! mirror) and one chunk with bounds per cluster, for culling. Mirror polygons' triangles come
//! last, grouped by mirror, so the direct pass can draw each mirror with its own stencil value.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::chunks::{Chunk, IndexRun};
use crate::geometry::Aabb;
use crate::world::World;

/// One shading-mesh vertex as the shaders read it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub diffuse: [f32; 3],
    /// Polygon id and mirror index + 1 (0: not a mirror).
    pub ids: [u32; 2],
}

/// The CPU side of the scene's draws: which index ranges hold what, so a frame's draw list is
/// made of ranges without a GPU (and measured without one: `benches/walk.rs`).
pub struct DrawIndex {
    /// One chunk per cluster of the scene's [`crate::scene::ClusterTable`], in cluster order:
    /// its index range, its box and the polygons it draws.
    pub chunks: Vec<Chunk>,
    /// The chunks' culling groups.
    pub groups: super::chunks::ChunkGroups,
    /// The chunks that hold a mirror's polygons, ascending.
    pub mirror_chunks: Vec<u32>,
    /// The whole index buffer as runs: ordinary polygons, then one run per mirror.
    pub runs: Vec<IndexRun>,
    /// Per polygon index, its run `(first index, index count)` in the index buffer (triangles
    /// are in polygon order within each run).
    pub polygon_runs: Vec<(u32, u32)>,
    pub drawn_polygons: u32,
}

pub struct GpuScene {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub triangle_count: u32,
    pub draws: DrawIndex,
    /// The occlusion test's quantised corners, one texel per triangle
    /// (`frame::occlusion::corners`); only where compute passes read the scene and the texture
    /// fits the adapter.
    pub corners: Option<wgpu::TextureView>,
}

/// The shading mesh as the GPU draws it: vertices, the static index buffer, and its draw index.
pub fn mesh_buffers(world: &World) -> (Vec<GpuVertex>, Vec<u32>, DrawIndex) {
    let mesh = &world.mesh;
    let scene = &world.scene;
    let verts: Vec<GpuVertex> = (0..mesh.positions.len())
        .map(|v| {
            let id = mesh.vertex_polygon[v];
            let mirror = scene.mirror_of(id).map_or(0, |m| m as u32 + 1);
            GpuVertex {
                position: mesh.positions[v].to_array(),
                diffuse: world.vertex_diffuse[v].to_array(),
                ids: [id.0, mirror],
            }
        })
        .collect();
    // Triangle order: ordinary polygons, then each mirror's (each group in mesh order, so a
    // polygon's triangles stay consecutive and a cluster — an id run of one group — is one
    // index range).
    let mut order: Vec<Vec<usize>> = vec![Vec::new(); scene.mirrors.len() + 1];
    for (t, &id) in mesh.triangle_polygon.iter().enumerate() {
        order[scene.mirror_of(id).map_or(0, |m| m + 1)].push(t);
    }
    let mut indices: Vec<u32> = Vec::with_capacity(3 * mesh.triangles.len());
    let mut runs = Vec::new();
    let mut polygon_runs = vec![(0u32, 0u32); scene.polygon_count()];
    for (g, tris) in order.iter().enumerate() {
        let mirror = g.checked_sub(1);
        runs.push(IndexRun { first: indices.len() as u32, count: 3 * tris.len() as u32, mirror });
        for &t in tris {
            let run = &mut polygon_runs[mesh.triangle_polygon[t].index()];
            if run.1 == 0 {
                run.0 = indices.len() as u32;
            }
            debug_assert_eq!(run.0 + run.1, indices.len() as u32, "a polygon's triangles are consecutive");
            run.1 += 3;
            indices.extend_from_slice(&mesh.triangles[t]);
        }
    }
    let chunks = cluster_chunks(scene, &polygon_runs, &indices, |v| mesh.positions[v as usize]);
    let drawn_polygons = polygon_runs.iter().filter(|r| r.1 > 0).count() as u32;
    let groups = super::chunks::ChunkGroups::of(&chunks);
    let mirror_chunks = (0..chunks.len() as u32).filter(|&k| chunks[k as usize].mirror.is_some()).collect();
    (verts, indices, DrawIndex { chunks, groups, mirror_chunks, runs, polygon_runs, drawn_polygons })
}

impl GpuScene {
    /// The scene's buffers; `storage` also lets compute passes read the index list (the
    /// occlusion test copies visible clusters' triangles from it) and uploads the corners its
    /// per-triangle check reads.
    pub fn upload(device: &wgpu::Device, queue: &wgpu::Queue, world: &World, storage: bool) -> GpuScene {
        let (verts, indices, draws) = mesh_buffers(world);
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: if storage {
                wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE
            } else {
                wgpu::BufferUsages::INDEX
            },
        });
        let corners = storage
            .then(|| {
                super::frame::occlusion::corners::upload(device, queue, &draws.chunks, &indices, |v| {
                    Vec3::from_array(verts[v as usize].position)
                })
            })
            .flatten();
        GpuScene {
            corners,
            vertices,
            indices: index_buffer,
            index_count: indices.len() as u32,
            triangle_count: world.mesh.triangles.len() as u32,
            draws,
        }
    }
}

/// `(first index, polygon id)` of every polygon with triangles, by first index
/// ([`DrawIndex::polygon_starts`]).
pub struct PolygonStarts(Vec<(u32, u32)>);

impl PolygonStarts {
    /// The polygon the triangle at `index` belongs to (the last start at or before it).
    pub fn polygon_at(&self, index: u32) -> u32 {
        self.0[self.0.partition_point(|s| s.0 <= index) - 1].1
    }

    /// How many polygons start within the indices `range`.
    pub fn starting_in(&self, range: std::ops::Range<u32>) -> u32 {
        (self.0.partition_point(|s| s.0 < range.end) - self.0.partition_point(|s| s.0 < range.start)) as u32
    }
}

impl DrawIndex {
    /// The mirror whose run holds polygon `id`'s triangles (1-based; `None` for an ordinary
    /// polygon or one without triangles).
    pub fn mirror_of(&self, id: u32) -> Option<usize> {
        let &(first, count) = self.polygon_runs.get((id as usize).wrapping_sub(1))?;
        if count == 0 {
            return None;
        }
        self.runs.iter().find(|r| (r.first..r.first + r.count).contains(&first))?.mirror
    }

    /// Where each polygon with triangles starts in the buffer: the one index → polygon lookup.
    pub fn polygon_starts(&self) -> PolygonStarts {
        let mut starts: Vec<(u32, u32)> = (self.polygon_runs.iter().enumerate())
            .filter(|(_, run)| run.1 > 0)
            .map(|(p, run)| (run.0, p as u32 + 1))
            .collect();
        starts.sort_unstable();
        PolygonStarts(starts)
    }

    /// The index runs of `polygons` (1-based ids, ascending), neighbours merged, and how many
    /// of them have triangles: a polygon-granular set (the `ideal` frame's) as draw ranges.
    pub fn polygon_ranges(&self, polygons: impl IntoIterator<Item = u32>) -> (Vec<IndexRun>, u64) {
        let mut out: Vec<IndexRun> = Vec::new();
        let mut drawn = 0;
        for id in polygons {
            let Some(&(first, count)) = self.polygon_runs.get((id as usize).wrapping_sub(1)) else { continue };
            if count == 0 {
                continue;
            }
            drawn += 1;
            super::chunks::push_merged(&mut out, IndexRun { first, count, mirror: self.mirror_of(id) });
        }
        (out, drawn)
    }
}

/// One chunk per cluster of `scene`: the index range its polygons' triangles fill (one range:
/// a cluster is an id run of one mirror or none), bounded over the positions it draws.
fn cluster_chunks(
    scene: &crate::scene::Scene,
    polygon_runs: &[(u32, u32)],
    indices: &[u32],
    position: impl Fn(u32) -> glam::Vec3,
) -> Vec<Chunk> {
    let clusters = scene.clusters();
    (0..clusters.count() as u32)
        .map(|k| {
            let drawn = clusters.members(k).map(|id| polygon_runs[id as usize - 1]).filter(|r| r.1 > 0);
            let (mut first, mut end, mut polygons) = (u32::MAX, 0, 0);
            for (f, c) in drawn {
                debug_assert!(polygons == 0 || f == end, "cluster {k}'s triangles are one index range");
                first = first.min(f);
                end = end.max(f + c);
                polygons += 1;
            }
            let mirror = clusters.mirror[k as usize].map(|m| m as usize);
            if polygons == 0 {
                return Chunk { first_index: 0, index_count: 0, bounds: Aabb::EMPTY, polygons: 0, mirror };
            }
            Chunk { polygons, mirror, ..Chunk::over(indices, first, end - first, &position) }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::PolygonStarts;

    /// Polygon 2 at indices 0..6, polygon 1 at 6..9 (out of id order, as mirrors are), polygon 3
    /// at 9..21.
    #[test]
    fn polygon_starts_name_each_index_and_count_the_starts_in_a_range() {
        let starts = PolygonStarts(vec![(0, 2), (6, 1), (9, 3)]);
        let owners: Vec<u32> = (0..21).step_by(3).map(|i| starts.polygon_at(i)).collect();
        assert_eq!(owners, [2, 2, 1, 3, 3, 3, 3]);
        assert_eq!(starts.polygon_at(8), 1);
        assert_eq!(starts.starting_in(0..21), 3);
        assert_eq!(starts.starting_in(3..9), 1, "polygon 1 starts at 6; 9 is outside");
        assert_eq!(starts.starting_in(9..12), 1);
        assert_eq!(starts.starting_in(12..21), 0, "polygon 3 starts before the range");
    }
}
