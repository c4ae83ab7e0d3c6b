//! Where the bake's ID images come from: one trait, two implementations that compute the same
//! function — the GPU ID buffer (wgpu, original polygons, batched) and one ray per pixel centre
//! through the same off-axis frustum (the tracer's BVH). The ray source is also the reference
//! for the bake's own speed.

use rayon::prelude::*;
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::geometry::OffAxisFrustum;
use crate::gpu::GpuContext;
use crate::scene::NO_MIRROR;
use crate::world::World;

pub trait IdSource {
    fn name(&self) -> &'static str;
    /// The ID image (row-major from the top row, polygon ids, 0 = nothing) of each frustum.
    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>>;
}

/// One ray per pixel centre, first hit at or beyond the near plane.
pub struct RayIdSource<'w> {
    pub world: &'w World,
}

impl IdSource for RayIdSource<'_> {
    fn name(&self) -> &'static str {
        "ray"
    }

    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        Ok(frusta
            .iter()
            .map(|f| {
                (0..f.width * f.height)
                    .into_par_iter()
                    .map(|i| {
                        let r = f.pixel_ray(i % f.width, i / f.width);
                        let tmin = f.near_t(&r);
                        self.world.bvh.closest_hit(r.origin, r.dir, tmin, f32::INFINITY, NO_MIRROR).map_or(0, |h| h.polygon.0)
                    })
                    .collect()
            })
            .collect())
    }
}

/// The GPU ID buffer: the scene's own polygons (not the shading mesh) uploaded once, many
/// renders per submission into reused targets, one readback per batch.
pub struct GpuIdSource {
    ctx: GpuContext,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    vertices: wgpu::Buffer,
    vertex_count: u32,
    targets: Vec<(wgpu::Texture, wgpu::Texture)>,
    size: (u32, u32),
}

/// Renders per submission (a batch larger than this is split).
pub const GPU_BATCH: usize = 24;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct IdVertex {
    position: [f32; 3],
    id: u32,
}

const SHADER: &str = r#"
@group(0) @binding(0) var<uniform> clip_from_world: mat4x4<f32>;
struct VsOut { @builtin(position) position: vec4<f32>, @location(0) @interpolate(flat) id: u32 };
@vertex fn vs_main(@location(0) p: vec3<f32>, @location(1) id: u32) -> VsOut {
    var o: VsOut;
    o.position = clip_from_world * vec4<f32>(p, 1.0);
    o.id = id;
    return o;
}
@fragment fn fs_main(in: VsOut) -> @location(0) u32 { return in.id; }
"#;

impl GpuIdSource {
    pub fn new(ctx: GpuContext, world: &World) -> Result<GpuIdSource> {
        let scene = &world.scene;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let verts: Vec<IdVertex> = scene.triangles().iter().flat_map(|(t, id)| t.map(|v| IdVertex { position: scene.positions[v as usize].to_array(), id: id.0 })).collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("bake vertices"), contents: bytemuck::cast_slice(&verts), usage: wgpu::BufferUsages::VERTEX });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("bake id"), source: wgpu::ShaderSource::Wgsl(SHADER.into()) });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bake id"),
            entries: &[wgpu::BindGroupLayoutEntry { binding: 0, visibility: wgpu::ShaderStages::VERTEX, ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: true, min_binding_size: wgpu::BufferSize::new(64) }, count: None }],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("bake id"), bind_group_layouts: &[Some(&layout)], immediate_size: 0 });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("bake id"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout { array_stride: 16, step_mode: wgpu::VertexStepMode::Vertex, attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32] })],
            },
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState { format: wgpu::TextureFormat::Depth32Float, depth_write_enabled: Some(true), depth_compare: Some(wgpu::CompareFunction::Greater), stencil: Default::default(), bias: Default::default() }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState { module: &module, entry_point: Some("fs_main"), compilation_options: Default::default(), targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::R32Uint))] }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("bake ID pipeline on '{}': {e}", ctx.report.name)));
        }
        Ok(GpuIdSource { ctx, pipeline, layout, vertices, vertex_count: verts.len() as u32, targets: Vec::new(), size: (0, 0) })
    }

    fn ensure_targets(&mut self, size: (u32, u32), n: usize) {
        if self.size != size {
            self.targets.clear();
            self.size = size;
        }
        let d = &self.ctx.device;
        while self.targets.len() < n {
            let mk = |format, usage| {
                d.create_texture(&wgpu::TextureDescriptor {
                    label: Some("bake target"),
                    size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            self.targets.push((mk(wgpu::TextureFormat::R32Uint, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC), mk(wgpu::TextureFormat::Depth32Float, wgpu::TextureUsages::RENDER_ATTACHMENT)));
        }
    }
}

impl IdSource for GpuIdSource {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        let mut out = Vec::with_capacity(frusta.len());
        for batch in frusta.chunks(GPU_BATCH) {
            let size = (batch[0].width, batch[0].height);
            if batch.iter().any(|f| (f.width, f.height) != size) {
                return Err(Error::Usage("one ID batch must share one resolution".into()));
            }
            self.ensure_targets(size, batch.len());
            let device = &self.ctx.device;
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let mut uniforms = vec![0u8; 256 * batch.len()];
            for (k, f) in batch.iter().enumerate() {
                let m = f.clip_from_world().to_cols_array();
                uniforms[256 * k..256 * k + 64].copy_from_slice(bytemuck::cast_slice(&m));
            }
            let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("bake frusta"), contents: &uniforms, usage: wgpu::BufferUsages::UNIFORM });
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("bake frusta"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding { buffer: &ubuf, offset: 0, size: wgpu::BufferSize::new(64) }) }],
            });
            let row = size.0 * 4;
            let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let image_bytes = (padded * size.1) as u64;
            let readback = device.create_buffer(&wgpu::BufferDescriptor { label: Some("bake readback"), size: image_bytes * batch.len() as u64, usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ, mapped_at_creation: false });
            let mut enc = device.create_command_encoder(&Default::default());
            for (k, (color, depth)) in self.targets.iter().take(batch.len()).enumerate() {
                let cv = color.create_view(&Default::default());
                let dv = depth.create_view(&Default::default());
                {
                    let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("bake id"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment { view: &cv, depth_slice: None, resolve_target: None, ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store } })],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment { view: &dv, depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }), stencil_ops: None }),
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    });
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &group, &[(256 * k) as u32]);
                    pass.set_vertex_buffer(0, self.vertices.slice(..));
                    pass.draw(0..self.vertex_count, 0..1);
                }
                enc.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo { texture: color, mip_level: 0, origin: wgpu::Origin3d::ZERO, aspect: wgpu::TextureAspect::All },
                    wgpu::TexelCopyBufferInfo { buffer: &readback, layout: wgpu::TexelCopyBufferLayout { offset: image_bytes * k as u64, bytes_per_row: Some(padded), rows_per_image: Some(size.1) } },
                    wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
                );
            }
            self.ctx.queue.submit([enc.finish()]);
            let slice = readback.slice(..);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            self.ctx.wait();
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(Error::Gpu(format!("bake ID render on '{}': {e}", self.ctx.report.name)));
            }
            let data = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("bake readback: {e:?}")))?;
            for k in 0..batch.len() {
                let mut img = Vec::with_capacity((size.0 * size.1) as usize);
                for y in 0..size.1 {
                    let start = (image_bytes * k as u64 + (y * padded) as u64) as usize;
                    img.extend_from_slice(bytemuck::cast_slice::<u8, u32>(&data[start..start + row as usize]));
                }
                out.push(img);
            }
            drop(data);
            readback.unmap();
        }
        Ok(out)
    }
}
