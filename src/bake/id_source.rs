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

use super::mirrors::MirrorLayout;

pub trait IdSource {
    fn name(&self) -> &'static str;
    /// The ID image (row-major from the top row, polygon ids, 0 = nothing) of each frustum.
    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>>;
    /// Leave this mirror's polygons out of the following renders (map G renders through a
    /// mirror's own rectangle; ALGORITHM.md §3 excludes the mirror itself).
    fn set_skip_mirror(&mut self, mirror: Option<u32>);
}

/// One ray per pixel centre, first hit at or beyond the near plane; a mirror seen from its
/// front side shows its mirror-cell id.
pub struct RayIdSource<'w> {
    pub world: &'w World,
    pub mirrors: MirrorLayout,
    skip: u32,
}

impl<'w> RayIdSource<'w> {
    pub fn new(world: &'w World, mirrors: MirrorLayout) -> Self {
        RayIdSource { world, mirrors, skip: NO_MIRROR }
    }
}

impl IdSource for RayIdSource<'_> {
    fn name(&self) -> &'static str {
        "ray"
    }

    fn set_skip_mirror(&mut self, mirror: Option<u32>) {
        self.skip = mirror.unwrap_or(NO_MIRROR);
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
                        let Some(h) = self.world.bvh.closest_hit(r.origin, r.dir, tmin, f32::INFINITY, self.skip)
                        else {
                            return 0;
                        };
                        let scene = &self.world.scene;
                        match scene.mirror_of(h.polygon) {
                            Some(m) if r.dir.dot(scene.mirrors[m].plane.normal) < 0.0 => self
                                .mirrors
                                .cell_id(self.mirrors.cell_at(&scene.mirrors[m], m as u32, r.origin + r.dir * h.t)),
                            _ => h.polygon.0,
                        }
                    })
                    .collect()
            })
            .collect())
    }
}

/// The GPU ID buffer: the scene's own polygons (not the shading mesh) uploaded once; a batch of
/// renders goes into one atlas in one pass (a viewport each), with one readback.
pub struct GpuIdSource {
    ctx: GpuContext,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    mirror_table: wgpu::Buffer,
    /// Triangle chunks (first index, index count, bounds), spatially sorted, for culling
    /// each face's frustum.
    chunks: Vec<(u32, u32, crate::geometry::Aabb)>,
    /// The atlas (ids, depth), reused while the batch shape stays the same.
    target: Option<(wgpu::Texture, wgpu::Texture)>,
    /// Mirror index + 1 whose polygons are discarded (0: none).
    skip: u32,
    /// Triangles submitted so far (what a CPU driver's render costs).
    triangles_drawn: u64,
}

/// Triangles per culling chunk of the bake's index buffer: 32 was fastest in repeated runs of
/// `cargo bench --bench bake` (460–505 renders/s; 16, 64 and 128 gave 370–415, 512 gave 471).
const CHUNK_TRIANGLES: usize = 32;

fn morton3(x: u32, y: u32, z: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0x3ff;
        v = (v | (v << 16)) & 0x0300_00ff;
        v = (v | (v << 8)) & 0x0300_f00f;
        v = (v | (v << 4)) & 0x030c_30c3;
        (v | (v << 2)) & 0x0924_9249
    }
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

/// Renders per submission (a batch larger than this is split).
pub const GPU_BATCH: usize = 24;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct IdVertex {
    position: [f32; 3],
    /// Polygon id and mirror index + 1 (0: not a mirror).
    id: [u32; 2],
}

// Mirror polygons seen from the front write their mirror cell's id (the layout's rule, as in
// `MirrorLayout::cell_at`): per mirror the rectangle origin, u/|u|², v/|v|² and the normal.
const SHADER: &str = r#"
struct Draw { clip_from_world: mat4x4<f32>, eye: vec4<f32>, params: vec4<u32> };
struct Mirrors { params: vec4<u32>, rects: array<vec4<f32>, 256> };
@group(0) @binding(0) var<uniform> draw: Draw;
@group(0) @binding(1) var<uniform> mirrors: Mirrors;
struct VsOut { @builtin(position) position: vec4<f32>, @location(0) world: vec3<f32>, @location(1) @interpolate(flat) id: vec2<u32> };
@vertex fn vs_main(@location(0) p: vec3<f32>, @location(1) id: vec2<u32>) -> VsOut {
    var o: VsOut;
    o.position = draw.clip_from_world * vec4<f32>(p, 1.0);
    o.world = p;
    o.id = id;
    return o;
}
@fragment fn fs_main(in: VsOut) -> @location(0) u32 {
    if (draw.params.x != 0u && in.id.y == draw.params.x) { discard; }
    if (in.id.y == 0u) { return in.id.x; }
    let m = in.id.y - 1u;
    let origin = mirrors.rects[4u * m].xyz;
    let normal = mirrors.rects[4u * m + 3u].xyz;
    if (dot(draw.eye.xyz - origin, normal) <= 0.0) { return in.id.x; }
    let n = mirrors.params.y;
    let d = in.world - origin;
    let s = dot(d, mirrors.rects[4u * m + 1u].xyz);
    let t = dot(d, mirrors.rects[4u * m + 2u].xyz);
    let i = u32(clamp(floor(s * f32(n)), 0.0, f32(n - 1u)));
    let j = u32(clamp(floor(t * f32(n)), 0.0, f32(n - 1u)));
    return mirrors.params.x + m * n * n + j * n + i;
}
"#;

impl GpuIdSource {
    pub fn new(ctx: GpuContext, world: &World, mirrors: MirrorLayout) -> Result<GpuIdSource> {
        if world.scene.mirrors.len() > 64 {
            return Err(Error::Gpu(format!(
                "the GPU ID source supports 64 mirrors, the scene has {}",
                world.scene.mirrors.len()
            )));
        }
        let scene = &world.scene;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // Polygons in Morton order of their centroids, so that chunks are compact in space and
        // a face frustum keeps only the chunks it can see. (Draw order only matters for exact
        // depth ties between coplanar duplicates.) Indexed, one vertex per polygon corner: the
        // vertex stage shades a quad's shared corners once.
        let b = scene.bounds;
        let extent = b.size().max(glam::Vec3::splat(1e-30));
        let key = |id: crate::ids::PolygonId| {
            let p = scene.polygon(id);
            let c = p.iter().map(|&v| scene.positions[v as usize]).sum::<glam::Vec3>() / p.len() as f32;
            let q = ((c - b.min) / extent * 1023.0).clamp(glam::Vec3::ZERO, glam::Vec3::splat(1023.0));
            morton3(q.x as u32, q.y as u32, q.z as u32)
        };
        let mut polygons: Vec<crate::ids::PolygonId> = scene.drawn_polygon_ids().collect();
        polygons.sort_by_cached_key(|&id| key(id));
        let (mut verts, mut indices): (Vec<IdVertex>, Vec<u32>) = (Vec::new(), Vec::new());
        for &id in &polygons {
            let p = scene.polygon(id);
            let base = verts.len() as u32;
            let ids = [id.0, scene.mirror_of(id).map_or(0, |m| m as u32 + 1)];
            verts.extend(p.iter().map(|&v| IdVertex { position: scene.positions[v as usize].to_array(), id: ids }));
            for k in 1..p.len() as u32 - 1 {
                indices.extend([base, base + k, base + k + 1]);
            }
        }
        let mut table = vec![0f32; 4 + 256 * 4];
        table[0] = f32::from_bits(mirrors.base_id);
        table[1] = f32::from_bits(mirrors.mirror_grid);
        for (m, mi) in scene.mirrors.iter().enumerate() {
            let r = &mi.rect;
            let rows = [
                r.origin.extend(0.0),
                (r.u / r.u.length_squared()).extend(0.0),
                (r.v / r.v.length_squared()).extend(0.0),
                mi.plane.normal.extend(0.0),
            ];
            for (k, row) in rows.iter().enumerate() {
                table[4 + (4 * m + k) * 4..4 + (4 * m + k) * 4 + 4].copy_from_slice(&row.to_array());
            }
        }
        let mirror_table = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bake mirrors"),
            contents: bytemuck::cast_slice(&table),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let chunks = indices
            .chunks(3 * CHUNK_TRIANGLES)
            .enumerate()
            .map(|(k, is)| {
                let mut bounds = crate::geometry::Aabb::EMPTY;
                for &i in is {
                    bounds.grow(glam::Vec3::from_array(verts[i as usize].position));
                }
                ((k * 3 * CHUNK_TRIANGLES) as u32, is.len() as u32, bounds)
            })
            .collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bake vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bake indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("bake id"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bake id"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(96),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("bake id"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("bake id"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 20,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32x2],
                })],
            },
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::R32Uint))],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("bake ID pipeline on '{}': {e}", ctx.report.name)));
        }
        Ok(GpuIdSource {
            ctx,
            pipeline,
            layout,
            vertices,
            indices,
            mirror_table,
            chunks,
            target: None,
            skip: 0,
            triangles_drawn: 0,
        })
    }

    /// Triangles submitted by every render so far (after each face's frustum culling).
    pub fn triangles_drawn(&self) -> u64 {
        self.triangles_drawn
    }

    fn ensure_target(&mut self, size: (u32, u32)) {
        if self.target.as_ref().is_some_and(|(t, _)| (t.width(), t.height()) == size) {
            return;
        }
        let d = &self.ctx.device;
        let mk = |format, usage| crate::gpu::frame::texture(d, "bake atlas", size, format, usage);
        self.target = Some((
            mk(wgpu::TextureFormat::R32Uint, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC),
            mk(wgpu::TextureFormat::Depth32Float, wgpu::TextureUsages::RENDER_ATTACHMENT),
        ));
    }
}

impl IdSource for GpuIdSource {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn set_skip_mirror(&mut self, mirror: Option<u32>) {
        self.skip = mirror.map_or(0, |m| m + 1);
    }

    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        let mut out = Vec::with_capacity(frusta.len());
        for batch in frusta.chunks(GPU_BATCH) {
            let (w, h) = (batch[0].width, batch[0].height);
            if batch.iter().any(|f| (f.width, f.height) != (w, h)) {
                return Err(Error::Usage("one ID batch must share one resolution".into()));
            }
            // One atlas, one render pass (a viewport per face), one copy: on CPU drivers the
            // per-pass and per-copy overhead, not the triangles, is what a small render costs.
            let cols = (batch.len() as f64).sqrt().ceil() as u32;
            let rows = (batch.len() as u32).div_ceil(cols);
            let atlas = (cols * w, rows * h);
            self.ensure_target(atlas);
            let device = &self.ctx.device;
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let mut uniforms = vec![0u8; 256 * batch.len()];
            for (k, f) in batch.iter().enumerate() {
                let m = f.clip_from_world().to_cols_array();
                uniforms[256 * k..256 * k + 64].copy_from_slice(bytemuck::cast_slice(&m));
                uniforms[256 * k + 64..256 * k + 80]
                    .copy_from_slice(bytemuck::cast_slice(&f.eye.extend(1.0).to_array()));
                uniforms[256 * k + 80..256 * k + 84].copy_from_slice(&self.skip.to_le_bytes());
            }
            let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("bake frusta"),
                contents: &uniforms,
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("bake frusta"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &ubuf,
                            offset: 0,
                            size: wgpu::BufferSize::new(96),
                        }),
                    },
                    wgpu::BindGroupEntry { binding: 1, resource: self.mirror_table.as_entire_binding() },
                ],
            });
            let row = atlas.0 * 4;
            let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("bake readback"),
                size: (padded * atlas.1) as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            let mut enc = device.create_command_encoder(&Default::default());
            let (color, depth) = self.target.as_ref().expect("ensured above");
            {
                let cv = color.create_view(&Default::default());
                let dv = depth.create_view(&Default::default());
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("bake id"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &cv,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &dv,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(0.0),
                            store: wgpu::StoreOp::Store,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_vertex_buffer(0, self.vertices.slice(..));
                pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                for (k, f) in batch.iter().enumerate() {
                    let (cx, cy) = ((k as u32 % cols) * w, (k as u32 / cols) * h);
                    pass.set_viewport(cx as f32, cy as f32, w as f32, h as f32, 0.0, 1.0);
                    pass.set_scissor_rect(cx, cy, w, h);
                    pass.set_bind_group(0, &group, &[(256 * k) as u32]);
                    let planes = crate::geometry::frustum_planes(&f.clip_from_world().as_dmat4());
                    let mut run: Option<(u32, u32)> = None;
                    for &(first, count, ref bounds) in &self.chunks {
                        if crate::geometry::box_outside(&planes, bounds) {
                            continue;
                        }
                        run = match run {
                            Some((s0, c0)) if s0 + c0 == first => Some((s0, c0 + count)),
                            Some((s0, c0)) => {
                                pass.draw_indexed(s0..s0 + c0, 0, 0..1);
                                self.triangles_drawn += c0 as u64 / 3;
                                Some((first, count))
                            }
                            None => Some((first, count)),
                        };
                    }
                    if let Some((s0, c0)) = run {
                        pass.draw_indexed(s0..s0 + c0, 0, 0..1);
                        self.triangles_drawn += c0 as u64 / 3;
                    }
                }
            }
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: color,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(atlas.1),
                    },
                },
                wgpu::Extent3d { width: atlas.0, height: atlas.1, depth_or_array_layers: 1 },
            );
            self.ctx.queue.submit([enc.finish()]);
            let slice = readback.slice(..);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            self.ctx.wait();
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(Error::Gpu(format!("bake ID render on '{}': {e}", self.ctx.report.name)));
            }
            let data = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("bake readback: {e:?}")))?;
            let texels: &[u32] = bytemuck::cast_slice(&data);
            let stride = (padded / 4) as usize;
            for k in 0..batch.len() {
                let (cx, cy) = ((k as u32 % cols) * w, (k as u32 / cols) * h);
                let mut img = Vec::with_capacity((w * h) as usize);
                for y in 0..h {
                    let start = (cy + y) as usize * stride + cx as usize;
                    img.extend_from_slice(&texels[start..start + w as usize]);
                }
                out.push(img);
            }
            drop(data);
            readback.unmap();
        }
        Ok(out)
    }
}
