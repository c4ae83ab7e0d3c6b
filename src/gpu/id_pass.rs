//! The bake's ID buffer on the GPU (docs/METHOD.md §2–§4): the scene's own polygons (not the
//! shading mesh) uploaded once, indexed (one vertex per polygon corner), culled per face frustum
//! in the scene's clusters (`scene::ClusterTable`, the unit the walkthrough culls and draws); a
//! batch of off-axis renders goes into one atlas in one pass (a viewport each) with one
//! readback. `bake::IdSource` wraps it; the ray source computes the same
//! function.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::chunks::{runs_inside_grouped, Chunk, ChunkGroups};
use super::context::GpuContext;
use super::readback::PendingReadback;
use super::texture::{texture, view};
use super::uniforms::{block_binding, block_offset, dynamic_entry, static_entry, upload_blocks};
use crate::error::{Error, Result};
use crate::geometry::{frustum_planes, OffAxisFrustum};
use crate::ids::PolygonId;
use crate::pvs::MirrorLayout;
use crate::world::World;

/// Renders per submission (a batch larger than this is split).
pub const GPU_BATCH: usize = 24;

/// Most mirrors the ID pass's mirror table holds.
pub const MAX_ID_MIRRORS: usize = 64;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct IdVertex {
    position: [f32; 3],
    /// Polygon id and mirror index + 1 (0: not a mirror).
    id: [u32; 2],
}

/// One face render's uniforms (`Draw` in id_pass.wgsl), padded to a dynamic-offset block.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct IdDraw {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    /// x: mirror index + 1 left out (0: none).
    params: [u32; 4],
    _pad: [f32; 40],
}
const _: () = assert!(super::uniforms::is_aligned_block::<IdDraw>());

/// `Mirrors` in id_pass.wgsl: the mirror-cell id rule's data.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MirrorCellTable {
    /// x: the first mirror-cell id, y: mirror cells per side.
    params: [u32; 4],
    /// Per mirror: rectangle origin, u/|u|², v/|v|², normal.
    rects: [[f32; 4]; 4 * MAX_ID_MIRRORS],
}

pub struct IdPass {
    ctx: GpuContext,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    mirror_table: wgpu::Buffer,
    /// The scene's clusters as index ranges of this pass's buffer, for culling each face's
    /// frustum.
    chunks: Vec<Chunk>,
    /// Their culling groups (the frame's mechanism: a group's box is tested before its chunks).
    groups: ChunkGroups,
    /// The atlas (ids, depth), reused while the batch shape stays the same.
    target: Option<(wgpu::Texture, wgpu::Texture)>,
    /// Mirror index + 1 whose polygons are discarded (0: none).
    skip: u32,
    /// Triangles submitted so far (what a CPU driver's render costs).
    triangles_drawn: u64,
}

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

impl IdPass {
    pub fn new(ctx: GpuContext, world: &World, mirrors: &MirrorLayout) -> Result<IdPass> {
        let scene = &world.scene;
        if scene.mirrors.len() > MAX_ID_MIRRORS {
            return Err(Error::Gpu(format!(
                "the GPU ID pass supports {MAX_ID_MIRRORS} mirrors, scene '{}' has {}",
                scene.name,
                scene.mirrors.len()
            )));
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // The scene's clusters, each one index range culled by its box like the walkthrough
        // culls it, laid out in Morton order of their boxes' centres: the clusters a face
        // frustum keeps then lie next to each other in the buffer and merge into few draws (in
        // id order they scatter, and paper-hall's renders took 1.4-1.8x as long). Draw order
        // only matters for exact depth ties between coplanar duplicates. Indexed, one vertex
        // per polygon corner: the vertex stage shades a quad's shared corners once.
        let clusters = scene.clusters();
        let b = scene.bounds;
        let extent = b.size().max(glam::Vec3::splat(1e-30));
        let mut order: Vec<u32> = (0..clusters.count() as u32).collect();
        order.sort_by_cached_key(|&k| {
            let c = clusters.bounds[k as usize].center();
            let q = ((c - b.min) / extent * 1023.0).clamp(glam::Vec3::ZERO, glam::Vec3::splat(1023.0));
            (morton3(q.x as u32, q.y as u32, q.z as u32), k)
        });
        let (mut verts, mut indices): (Vec<IdVertex>, Vec<u32>) = (Vec::new(), Vec::new());
        let mut chunks = Vec::with_capacity(clusters.count());
        for k in order {
            let first = indices.len() as u32;
            for id in clusters.members(k).map(PolygonId).filter(|id| !scene.polygon_hidden[id.index()]) {
                let p = scene.polygon(id);
                let base = verts.len() as u32;
                let ids = [id.0, scene.mirror_of(id).map_or(0, |m| m as u32 + 1)];
                verts.extend(p.iter().map(|&v| IdVertex { position: scene.positions[v as usize].to_array(), id: ids }));
                for k in 1..p.len() as u32 - 1 {
                    indices.extend([base, base + k, base + k + 1]);
                }
            }
            let count = indices.len() as u32 - first;
            // The cluster's box holds its hidden polygons too: conservative.
            let bounds = clusters.bounds[k as usize];
            chunks.push(Chunk { first_index: first, index_count: count, bounds, polygons: 0, mirror: None });
        }
        let mut table = MirrorCellTable {
            params: [mirrors.base_id, mirrors.mirror_grid, 0, 0],
            rects: [[0.0; 4]; 4 * MAX_ID_MIRRORS],
        };
        for (m, mi) in scene.mirrors.iter().enumerate() {
            let r = &mi.rect;
            table.rects[4 * m] = r.origin.extend(0.0).to_array();
            table.rects[4 * m + 1] = (r.u / r.u.length_squared()).extend(0.0).to_array();
            table.rects[4 * m + 2] = (r.v / r.v.length_squared()).extend(0.0).to_array();
            table.rects[4 * m + 3] = mi.plane.normal.extend(0.0).to_array();
        }
        let mirror_table = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("id pass mirrors"),
            contents: bytemuck::bytes_of(&table),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("id pass vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("id pass indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("id_pass.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("id_pass.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("id pass"),
            entries: &[
                dynamic_entry::<IdDraw>(0, wgpu::ShaderStages::VERTEX_FRAGMENT),
                static_entry(1, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("id pass"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("id pass"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<IdVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32x2],
                })],
            },
            // Two-sided: a face box sees back faces as well (the scenes are not closed).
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
            return Err(Error::Gpu(format!("ID pass pipeline on '{}': {e}", ctx.report.name)));
        }
        Ok(IdPass {
            ctx,
            pipeline,
            layout,
            vertices,
            indices,
            mirror_table,
            groups: ChunkGroups::of(&chunks),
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

    /// Leaves mirror `mirror`'s polygons out of the following renders (map G renders through
    /// the mirror's own rectangle).
    pub fn set_skip_mirror(&mut self, mirror: Option<u32>) {
        self.skip = mirror.map_or(0, |m| m + 1);
    }

    fn ensure_target(&mut self, size: (u32, u32)) {
        if self.target.as_ref().is_some_and(|(t, _)| (t.width(), t.height()) == size) {
            return;
        }
        let d = &self.ctx.device;
        let ids = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        self.target = Some((
            texture(d, "id atlas", size, wgpu::TextureFormat::R32Uint, ids),
            texture(
                d,
                "id atlas depth",
                size,
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
        ));
    }

    /// The ID image (row-major from the top row) of each frustum; every frustum of one call
    /// shares one resolution.
    pub fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        let mut out = Vec::with_capacity(frusta.len());
        for batch in frusta.chunks(GPU_BATCH) {
            self.render_atlas(batch, &mut out)?;
        }
        Ok(out)
    }

    /// One atlas, one render pass (a viewport per face), one copy: on CPU drivers the per-pass
    /// and per-copy overhead, not the triangles, is what a small render costs.
    fn render_atlas(&mut self, batch: &[OffAxisFrustum], out: &mut Vec<Vec<u32>>) -> Result<()> {
        let (w, h) = (batch[0].width, batch[0].height);
        if batch.iter().any(|f| (f.width, f.height) != (w, h)) {
            return Err(Error::Gpu("one ID batch must share one resolution".into()));
        }
        let cols = (batch.len() as f64).sqrt().ceil() as u32;
        let rows = (batch.len() as u32).div_ceil(cols);
        let atlas = (cols * w, rows * h);
        self.ensure_target(atlas);
        let device = &self.ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let draws: Vec<IdDraw> = batch
            .iter()
            .map(|f| IdDraw {
                clip_from_world: f.clip_from_world().to_cols_array_2d(),
                eye: f.eye.extend(1.0).to_array(),
                params: [self.skip, 0, 0, 0],
                _pad: [0.0; 40],
            })
            .collect();
        let draw_buffer = upload_blocks(device, "id pass frusta", &draws);
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("id pass frusta"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: block_binding::<IdDraw>(&draw_buffer) },
                wgpu::BindGroupEntry { binding: 1, resource: self.mirror_table.as_entire_binding() },
            ],
        });
        let mut enc = device.create_command_encoder(&Default::default());
        let (color, depth) = self.target.as_ref().expect("ensured above");
        {
            let (cv, dv) = (view(color), view(depth));
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("id pass"),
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
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
            let mut runs = Vec::new();
            for (k, f) in batch.iter().enumerate() {
                let (cx, cy) = ((k as u32 % cols) * w, (k as u32 / cols) * h);
                pass.set_viewport(cx as f32, cy as f32, w as f32, h as f32, 0.0, 1.0);
                pass.set_scissor_rect(cx, cy, w, h);
                pass.set_bind_group(0, &group, &[block_offset::<IdDraw>(k)]);
                runs.clear();
                let planes = frustum_planes(&f.clip_from_world().as_dmat4());
                runs_inside_grouped(&self.chunks, &self.groups, None, &planes, &mut runs);
                for r in &runs {
                    pass.draw_indexed(r.first..r.first + r.count, 0, 0..1);
                    self.triangles_drawn += r.count as u64 / 3;
                }
            }
        }
        let pending = PendingReadback::record(device, &mut enc, color, 0, 4);
        self.ctx.queue.submit([enc.finish()]);
        let bytes = pending.finish(&self.ctx);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("ID pass render on '{}': {e}", self.ctx.report.name)));
        }
        let bytes = bytes?;
        let texels: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes);
        let stride = atlas.0 as usize;
        for k in 0..batch.len() {
            let (cx, cy) = ((k as u32 % cols) * w, (k as u32 / cols) * h);
            let mut img = Vec::with_capacity((w * h) as usize);
            for y in 0..h {
                let start = (cy + y) as usize * stride + cx as usize;
                img.extend_from_slice(&texels[start..start + w as usize]);
            }
            out.push(img);
        }
        Ok(())
    }
}
