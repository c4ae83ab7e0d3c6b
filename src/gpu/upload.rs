//! The scene on the GPU, uploaded once: the diffuse-shading mesh (position, diffuse, polygon id,
//! mirror) and triangle chunks with bounds for frustum culling.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use wgpu::util::DeviceExt;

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

/// A run of consecutive triangles (of consecutive polygons) with its bounds.
#[derive(Clone, Copy, Debug)]
pub struct Chunk {
    pub first_index: u32,
    pub index_count: u32,
    pub bounds: Aabb,
}

/// Triangles per culling chunk: small enough to cull well, large enough to keep draw calls few.
pub const CHUNK_TRIANGLES: usize = 256;

pub struct GpuScene {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub triangle_count: u32,
    pub chunks: Vec<Chunk>,
}

impl GpuScene {
    pub fn upload(device: &wgpu::Device, world: &World) -> GpuScene {
        let mesh = &world.mesh;
        let scene = &world.scene;
        let verts: Vec<GpuVertex> = (0..mesh.positions.len())
            .map(|v| {
                let id = mesh.vertex_polygon[v];
                let mirror = scene.mirror_of(id).map_or(0, |m| m as u32 + 1);
                GpuVertex { position: mesh.positions[v].to_array(), diffuse: world.vertex_diffuse[v].to_array(), ids: [id.0, mirror] }
            })
            .collect();
        let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        let chunks = mesh
            .triangles
            .chunks(CHUNK_TRIANGLES)
            .enumerate()
            .map(|(k, tris)| {
                let mut b = Aabb::EMPTY;
                for t in tris {
                    for &v in t {
                        b.grow(mesh.positions[v as usize]);
                    }
                }
                Chunk { first_index: (k * CHUNK_TRIANGLES * 3) as u32, index_count: (tris.len() * 3) as u32, bounds: b }
            })
            .collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("scene vertices"), contents: bytemuck::cast_slice(&verts), usage: wgpu::BufferUsages::VERTEX });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("scene indices"), contents: bytemuck::cast_slice(&indices), usage: wgpu::BufferUsages::INDEX });
        GpuScene { vertices, indices: index_buffer, index_count: indices.len() as u32, triangle_count: mesh.triangles.len() as u32, chunks }
    }
}

/// Is the box entirely on the negative side of one of the planes (`n·x + d < 0`)?
pub fn box_outside(planes: &[[f64; 4]], b: &Aabb) -> bool {
    planes.iter().any(|p| {
        // The box corner furthest along the plane normal.
        let c = Vec3::new(if p[0] >= 0.0 { b.max.x } else { b.min.x }, if p[1] >= 0.0 { b.max.y } else { b.min.y }, if p[2] >= 0.0 { b.max.z } else { b.min.z });
        p[0] * c.x as f64 + p[1] * c.y as f64 + p[2] * c.z as f64 + p[3] < 0.0
    })
}

/// Frustum planes (n·x + d ≥ 0 inside) of a reversed-Z infinite clip matrix: left, right,
/// bottom, top, near.
pub fn frustum_planes(clip: &glam::DMat4) -> Vec<[f64; 4]> {
    let r = |i: usize| glam::DVec4::new(clip.x_axis[i], clip.y_axis[i], clip.z_axis[i], clip.w_axis[i]);
    let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
    [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 - r2].iter().map(|p| p.to_array()).collect()
}
