//! The scene on the GPU, uploaded once: the diffuse-shading mesh (position, diffuse, polygon id,
//! mirror) and triangle chunks with bounds for frustum culling. Mirror polygons' triangles come
//! last, grouped by mirror, so the direct pass can draw each mirror with its own stencil value.

use bytemuck::{Pod, Zeroable};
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

/// Triangles per culling chunk: small enough to cull well, large enough to keep draw calls few.
pub const CHUNK_TRIANGLES: usize = 256;

pub struct GpuScene {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub triangle_count: u32,
    pub chunks: Vec<Chunk>,
    /// The whole index buffer as runs: ordinary polygons, then one run per mirror.
    pub runs: Vec<IndexRun>,
    /// Per polygon index, its run `(first index, index count)` in `indices` (triangles are in
    /// polygon order), so a visible set becomes an index list by copying runs.
    pub polygon_runs: Vec<(u32, u32)>,
    /// The index data, kept to build per-frame index lists from polygon sets.
    pub index_data: Vec<u32>,
    pub drawn_polygons: u32,
}

impl GpuScene {
    pub fn upload(device: &wgpu::Device, world: &World) -> GpuScene {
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
        // Triangle order: ordinary polygons, then each mirror's (each group in mesh order, so
        // a polygon's triangles stay consecutive).
        let mut order: Vec<Vec<usize>> = vec![Vec::new(); scene.mirrors.len() + 1];
        for (t, &id) in mesh.triangle_polygon.iter().enumerate() {
            order[scene.mirror_of(id).map_or(0, |m| m + 1)].push(t);
        }
        let mut indices: Vec<u32> = Vec::with_capacity(3 * mesh.triangles.len());
        let mut chunks = Vec::new();
        let mut runs = Vec::new();
        let mut polygon_runs = vec![(0u32, 0u32); scene.polygon_count()];
        for (g, tris) in order.iter().enumerate() {
            let mirror = g.checked_sub(1);
            runs.push(IndexRun { first: indices.len() as u32, count: 3 * tris.len() as u32, mirror });
            for piece in tris.chunks(CHUNK_TRIANGLES) {
                let mut bounds = Aabb::EMPTY;
                let first_index = indices.len() as u32;
                let mut polygons = 0;
                for &t in piece {
                    let run = &mut polygon_runs[mesh.triangle_polygon[t].index()];
                    if run.1 == 0 {
                        run.0 = indices.len() as u32;
                        polygons += 1;
                    }
                    debug_assert_eq!(run.0 + run.1, indices.len() as u32, "a polygon's triangles are consecutive");
                    run.1 += 3;
                    for &v in &mesh.triangles[t] {
                        bounds.grow(mesh.positions[v as usize]);
                        indices.push(v);
                    }
                }
                chunks.push(Chunk { first_index, index_count: 3 * piece.len() as u32, bounds, polygons, mirror });
            }
        }
        let drawn_polygons = polygon_runs.iter().filter(|r| r.1 > 0).count() as u32;
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        GpuScene {
            vertices,
            indices: index_buffer,
            index_count: indices.len() as u32,
            triangle_count: mesh.triangles.len() as u32,
            chunks,
            runs,
            polygon_runs,
            index_data: indices,
            drawn_polygons,
        }
    }

    /// The mirror whose run holds polygon `id`'s triangles (1-based; `None` for an ordinary
    /// polygon or one without triangles).
    pub fn mirror_of(&self, id: u32) -> Option<usize> {
        let &(first, count) = self.polygon_runs.get((id as usize).wrapping_sub(1))?;
        if count == 0 {
            return None;
        }
        self.runs.iter().find(|r| (r.first..r.first + r.count).contains(&first))?.mirror
    }

    /// Appends the index runs of `polygons` (1-based ids, ascending) to `out`, merging
    /// neighbours; returns how many of them have triangles.
    pub fn append_polygons(&self, polygons: impl IntoIterator<Item = u32>, out: &mut Vec<u32>) -> u32 {
        let mut drawn = 0;
        let mut pending: Option<(u32, u32)> = None;
        for id in polygons {
            let Some(&(first, count)) = self.polygon_runs.get((id as usize).wrapping_sub(1)) else { continue };
            if count == 0 {
                continue;
            }
            drawn += 1;
            pending = match pending {
                Some((f, c)) if f + c == first => Some((f, c + count)),
                Some((f, c)) => {
                    out.extend_from_slice(&self.index_data[f as usize..(f + c) as usize]);
                    Some((first, count))
                }
                None => Some((first, count)),
            };
        }
        if let Some((f, c)) = pending {
            out.extend_from_slice(&self.index_data[f as usize..(f + c) as usize]);
        }
        drawn
    }
}
