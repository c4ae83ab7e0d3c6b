//! Raster frames: the direct view, then for each mirror path (a chain of mirrors seen in one
//! another) a stencil mark from the previous layer's ID buffer and the whole scene drawn
//! through the path's reflection transform, clipped beyond the last mirror's plane; then the
//! composite `L = (1 − k_r)·D + k_r·L_reflected`.
//!
//! Clip beyond the mirror plane: a fragment-shader discard against the plane with the tracer's
//! `mirror_clip_epsilon`, rather than an oblique near plane, because it is exact per pixel, keeps
//! the reversed-Z depth precision, and needs no optional feature (CLIP_DISTANCES).

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec3, Vec3};
use serde::Serialize;

use super::context::GpuContext;
use super::readback::read_texture_layer;
use super::upload::{box_outside, frustum_planes, GpuScene, GpuVertex};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::tracer::Frame;
use crate::world::World;

/// Most ID layers (direct + bounces) the raster core draws.
pub const MAX_LAYERS: usize = 5;
const MAX_MIRRORS: usize = 64;
const MAX_PATHS: usize = 512;
const DRAW_STRIDE: u64 = 256;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RasterMode {
    /// Everything, every mirror path.
    Brute,
    /// The same, with per-chunk frustum culling of direct and reflected draws and mirrors
    /// outside the (virtual) frustum skipped.
    Frustum,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RasterStats {
    pub mode: String,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub mirror_paths: usize,
    pub triangles_direct: u64,
    pub triangles_reflected: u64,
    pub draw_calls: u64,
    /// Submission to completion, without the readback.
    pub wall_seconds: f64,
    /// From timestamp queries, where the adapter has them.
    pub gpu_seconds: Option<f64>,
    pub readback_seconds: f64,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DrawUniform {
    clip_from_world: [[f32; 4]; 4],
    clip_plane: [f32; 4],
    params: [u32; 4],
    _pad: [f32; 40],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CompositeUniform {
    background: [f32; 4],
    params: [u32; 4],
    mirrors: [[f32; 4]; 2 * MAX_MIRRORS],
    eyes: [[f32; 4]; MAX_PATHS],
}

/// A chain of mirrors: path 0 is the direct view.
#[derive(Clone, Debug)]
struct MirrorPath {
    parent: usize,
    mirror: Option<usize>,
    level: usize,
    /// World → unfolded world (the composed reflections).
    unfold: DMat4,
    /// The eye mirrored through the path's mirrors.
    eye: DVec3,
    /// Stencil reference within its level (1..=255).
    stencil: u32,
}

struct LayerTargets {
    ids: wgpu::Texture,
    diffuse: wgpu::Texture,
    path: wgpu::Texture,
}

struct Targets {
    size: (u32, u32),
    layers: Vec<LayerTargets>,
    depth: wgpu::Texture,
    color: wgpu::Texture,
}

pub struct Renderer {
    pub ctx: GpuContext,
    pub scene: GpuScene,
    direct_pipeline: wgpu::RenderPipeline,
    reflected_pipeline: wgpu::RenderPipeline,
    mark_pipeline: wgpu::RenderPipeline,
    composite_pipeline: wgpu::RenderPipeline,
    draw_layout: wgpu::BindGroupLayout,
    mark_layout: wgpu::BindGroupLayout,
    composite_layout: wgpu::BindGroupLayout,
    targets: Option<Targets>,
    mirrors: Vec<(crate::geometry::Plane, f32, crate::geometry::Rect3)>,
    background: Vec3,
    clip_epsilon: f32,
    timestamps: Option<(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
}

/// A single-sample 2-D texture (shared by the raster core and the bake's ID source).
pub fn texture(device: &wgpu::Device, label: &str, size: (u32, u32), format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn view(t: &wgpu::Texture) -> wgpu::TextureView {
    t.create_view(&Default::default())
}

fn mat_f32(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}


impl Renderer {
    pub fn new(ctx: GpuContext, world: &World) -> Result<Renderer> {
        let scene = &world.scene;
        if scene.mirrors.len() > MAX_MIRRORS {
            return Err(Error::Gpu(format!("scene '{}' has {} mirrors; the raster core supports {MAX_MIRRORS}", scene.name, scene.mirrors.len())));
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let gpu_scene = GpuScene::upload(device, world);
        let scene_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("scene.wgsl"), source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()) });
        let composite_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("composite.wgsl"), source: wgpu::ShaderSource::Wgsl(include_str!("composite.wgsl").into()) });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: true, min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64) },
                count: None,
            }],
        });
        let tex_entry = |binding: u32, sample_type: wgpu::TextureSampleType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture { sample_type, view_dimension: wgpu::TextureViewDimension::D2, multisampled: false },
            count: None,
        };
        let mark_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mark"),
            entries: &[tex_entry(0, wgpu::TextureSampleType::Uint), tex_entry(1, wgpu::TextureSampleType::Uint)],
        });
        let mut comp_entries = vec![wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        }];
        for k in 0..MAX_LAYERS as u32 {
            comp_entries.push(tex_entry(1 + k, wgpu::TextureSampleType::Uint));
            comp_entries.push(tex_entry(6 + k, wgpu::TextureSampleType::Uint));
            comp_entries.push(tex_entry(11 + k, wgpu::TextureSampleType::Uint));
        }
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("composite"), entries: &comp_entries });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("scene"), bind_group_layouts: &[Some(&draw_layout)], immediate_size: 0 });
        let mark_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("mark"), bind_group_layouts: &[Some(&draw_layout), Some(&mark_layout)], immediate_size: 0 });
        let comp_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("composite"), bind_group_layouts: &[Some(&composite_layout)], immediate_size: 0 });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32x2],
        };
        let stencil_face = |compare, pass_op| wgpu::StencilFaceState { compare, fail_op: wgpu::StencilOperation::Keep, depth_fail_op: wgpu::StencilOperation::Keep, pass_op };
        let depth_state = |depth_write: bool, depth_compare, compare, pass_op| wgpu::DepthStencilState {
            format: ctx.depth_format,
            depth_write_enabled: Some(depth_write),
            depth_compare: Some(depth_compare),
            stencil: wgpu::StencilState { front: stencil_face(compare, pass_op), back: stencil_face(compare, pass_op), read_mask: 0xff, write_mask: 0xff },
            bias: Default::default(),
        };
        let scene_targets = [Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rg32Uint)), Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rgba32Uint))];
        let scene_pipeline = |label: &str, stencil_compare| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&scene_layout),
                vertex: wgpu::VertexState { module: &scene_shader, entry_point: Some("vs_main"), compilation_options: Default::default(), buffers: &[Some(vertex_layout.clone())] },
                // No culling: mirrored draws flip winding, and the scenes are not closed.
                primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                depth_stencil: Some(depth_state(true, wgpu::CompareFunction::Greater, stencil_compare, wgpu::StencilOperation::Keep)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState { module: &scene_shader, entry_point: Some("fs_main"), compilation_options: Default::default(), targets: &scene_targets }),
                multiview_mask: None,
                cache: None,
            })
        };
        let direct_pipeline = scene_pipeline("direct", wgpu::CompareFunction::Always);
        let reflected_pipeline = scene_pipeline("reflected", wgpu::CompareFunction::Equal);
        let mark_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mark"),
            layout: Some(&mark_pl),
            vertex: wgpu::VertexState { module: &scene_shader, entry_point: Some("vs_fullscreen"), compilation_options: Default::default(), buffers: &[] },
            primitive: Default::default(),
            depth_stencil: Some(depth_state(false, wgpu::CompareFunction::Always, wgpu::CompareFunction::Always, wgpu::StencilOperation::Replace)),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState { module: &scene_shader, entry_point: Some("fs_mark"), compilation_options: Default::default(), targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::R32Uint))] }),
            multiview_mask: None,
            cache: None,
        });
        let composite_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("composite"),
            layout: Some(&comp_pl),
            vertex: wgpu::VertexState { module: &composite_shader, entry_point: Some("vs_fullscreen"), compilation_options: Default::default(), buffers: &[] },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState { module: &composite_shader, entry_point: Some("fs_composite"), compilation_options: Default::default(), targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rgba32Uint))] }),
            multiview_mask: None,
            cache: None,
        });
        let timestamps = ctx.report.timestamps.then(|| {
            let qs = device.create_query_set(&wgpu::QuerySetDescriptor { label: Some("frame time"), ty: wgpu::QueryType::Timestamp, count: 2 });
            let resolve = device.create_buffer(&wgpu::BufferDescriptor { label: Some("ts resolve"), size: 16, usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC, mapped_at_creation: false });
            let read = device.create_buffer(&wgpu::BufferDescriptor { label: Some("ts read"), size: 16, usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ, mapped_at_creation: false });
            (qs, resolve, read)
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("creating the raster pipelines on '{}' ({}): {e}", ctx.report.name, ctx.report.backend)));
        }
        Ok(Renderer {
            scene: gpu_scene,
            direct_pipeline,
            reflected_pipeline,
            mark_pipeline,
            composite_pipeline,
            draw_layout,
            mark_layout,
            composite_layout,
            targets: None,
            mirrors: scene.mirrors.iter().map(|m| (m.plane, m.reflectance, m.rect)).collect(),
            background: scene.shading.background,
            clip_epsilon: scene.mirror_clip_epsilon(),
            timestamps,
            ctx,
        })
    }

    fn ensure_targets(&mut self, size: (u32, u32)) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let d = &self.ctx.device;
        let rt = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
        let layers = (0..MAX_LAYERS)
            .map(|k| LayerTargets {
                ids: texture(d, &format!("ids{k}"), size, wgpu::TextureFormat::Rg32Uint, rt),
                diffuse: texture(d, &format!("diffuse{k}"), size, wgpu::TextureFormat::Rgba32Uint, rt),
                path: texture(d, &format!("path{k}"), size, wgpu::TextureFormat::R32Uint, rt),
            })
            .collect();
        self.targets = Some(Targets {
            size,
            layers,
            depth: texture(d, "depth-stencil", size, self.ctx.depth_format, wgpu::TextureUsages::RENDER_ATTACHMENT),
            color: texture(d, "color", size, wgpu::TextureFormat::Rgba32Uint, rt),
        });
    }

    /// The mirror paths to draw, level by level (path 0 is the direct view).
    fn mirror_paths(&self, camera: &Camera, depth: usize, mode: RasterMode, view_proj: DMat4) -> Result<Vec<MirrorPath>> {
        let mut paths = vec![MirrorPath { parent: 0, mirror: None, level: 0, unfold: DMat4::IDENTITY, eye: camera.eye.as_dvec3(), stencil: 0 }];
        let mut level_start = 0;
        for level in 1..=depth {
            let level_end = paths.len();
            let mut stencil = 0;
            for q in level_start..level_end {
                for (m, (plane, _, rect)) in self.mirrors.iter().enumerate() {
                    let parent = &paths[q];
                    if parent.mirror == Some(m) {
                        continue;
                    }
                    // A mirror reflects only towards its front side.
                    if (parent.eye - plane.point.as_dvec3()).dot(plane.normal.as_dvec3()) <= 0.0 {
                        continue;
                    }
                    if mode == RasterMode::Frustum {
                        let planes = frustum_planes(&(view_proj * parent.unfold));
                        let corners = rect.corners();
                        let b = crate::geometry::Aabb::from_points(&corners);
                        if box_outside(&planes, &b) {
                            continue;
                        }
                    }
                    stencil += 1;
                    if stencil > 255 {
                        return Err(Error::Gpu(format!("more than 255 mirror paths at bounce {level}: lower --depth")));
                    }
                    let r = plane.reflection_matrix_f64();
                    paths.push(MirrorPath { parent: q, mirror: Some(m), level, unfold: parent.unfold * r, eye: r.transform_point3(parent.eye), stencil });
                }
            }
            level_start = level_end;
        }
        if paths.len() > MAX_PATHS {
            return Err(Error::Gpu(format!("{} mirror paths exceed the raster core's {MAX_PATHS}: lower --depth", paths.len())));
        }
        Ok(paths)
    }

    /// Renders `camera` with up to `depth` bounces and reads the frame back.
    pub fn render(&mut self, camera: &Camera, depth: u32, mode: RasterMode) -> Result<(Frame, RasterStats)> {
        let mut stats = self.draw(camera, depth, mode)?;
        let rb = Instant::now();
        let frame = self.read_back(depth)?;
        stats.readback_seconds = rb.elapsed().as_secs_f64();
        Ok((frame, stats))
    }

    /// Reads back the last drawn frame: `depth + 1` ID layers and the composited colour.
    pub fn read_back(&self, depth: u32) -> Result<Frame> {
        let t = self.targets.as_ref().ok_or_else(|| Error::Gpu("nothing drawn yet".into()))?;
        let size = t.size;
        let n = (size.0 * size.1) as usize;
        let mut ids = Vec::with_capacity(depth as usize + 1);
        for k in 0..=depth as usize {
            let bytes = read_texture_layer(&self.ctx, &t.layers[k].ids, 0, 8)?;
            let v: &[u32] = bytemuck::cast_slice(&bytes);
            ids.push((0..n).map(|i| v[2 * i]).collect::<Vec<u32>>());
        }
        let cbytes = read_texture_layer(&self.ctx, &t.color, 0, 16)?;
        let c: &[f32] = bytemuck::cast_slice(&cbytes);
        let color = (0..n).map(|i| Vec3::new(c[4 * i], c[4 * i + 1], c[4 * i + 2])).collect();
        Ok(Frame { width: size.0, height: size.1, color, ids })
    }

    /// Draws `camera` with up to `depth` bounces and waits for the GPU; no readback.
    pub fn draw(&mut self, camera: &Camera, depth: u32, mode: RasterMode) -> Result<RasterStats> {
        if depth as usize >= MAX_LAYERS {
            return Err(Error::Usage(format!("--depth {depth}: the raster core draws at most {} bounces", MAX_LAYERS - 1)));
        }
        camera.validate().map_err(Error::Usage)?;
        let size = (camera.width, camera.height);
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.ensure_targets(size);
        let view_proj = camera.view_projection_f64();
        let paths = self.mirror_paths(camera, depth as usize, mode, view_proj)?;
        let device = &self.ctx.device;
        let t = self.targets.as_ref().unwrap();

        // Per-draw uniforms (one per path) at 256-byte offsets.
        let draws: Vec<DrawUniform> = paths
            .iter()
            .enumerate()
            .map(|(p, path)| {
                let clip_plane = match path.mirror {
                    Some(m) => {
                        let pl = self.mirrors[m].0;
                        let n = pl.normal;
                        [n.x, n.y, n.z, -n.dot(pl.point) - self.clip_epsilon]
                    }
                    None => [0.0, 0.0, 0.0, 1.0],
                };
                let mirror_plus_one = path.mirror.map_or(0, |m| m as u32 + 1);
                DrawUniform { clip_from_world: mat_f32(view_proj * path.unfold), clip_plane, params: [path.parent as u32, mirror_plus_one, p as u32, path.level as u32], _pad: [0.0; 40] }
            })
            .collect();
        let draw_buffer = device.create_buffer(&wgpu::BufferDescriptor { label: Some("draws"), size: DRAW_STRIDE * draws.len() as u64, usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });
        self.ctx.queue.write_buffer(&draw_buffer, 0, bytemuck::cast_slice(&draws));
        let draw_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("draws"),
            layout: &self.draw_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding { buffer: &draw_buffer, offset: 0, size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64) }) }],
        });

        let mut stats = RasterStats { mode: format!("{mode:?}").to_lowercase(), width: size.0, height: size.1, depth, mirror_paths: paths.len() - 1, ..Default::default() };
        // Draw ranges per path (merged runs of visible chunks).
        let ranges: Vec<Vec<(u32, u32)>> = paths
            .iter()
            .map(|path| {
                if mode == RasterMode::Brute {
                    return vec![(0, self.scene.index_count)];
                }
                let mut planes = frustum_planes(&(view_proj * path.unfold));
                if let Some(m) = path.mirror {
                    let pl = self.mirrors[m].0;
                    let n = pl.normal.as_dvec3();
                    planes.push([n.x, n.y, n.z, -n.dot(pl.point.as_dvec3())]);
                }
                let mut out: Vec<(u32, u32)> = Vec::new();
                for c in &self.scene.chunks {
                    if box_outside(&planes, &c.bounds) {
                        continue;
                    }
                    match out.last_mut() {
                        Some((start, count)) if *start + *count == c.first_index => *count += c.index_count,
                        _ => out.push((c.first_index, c.index_count)),
                    }
                }
                out
            })
            .collect();

        let start = Instant::now();
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        let depth_view = view(&t.depth);
        let ts = self.timestamps.as_ref();
        let levels = depth as usize + 1;
        {
            // Layer 0's path ids are all 0: the direct view.
            let _clear = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("path0"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment { view: &view(&t.layers[0].path), depth_slice: None, resolve_target: None, ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store } })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
        }
        for level in 0..levels {
            let layer = &t.layers[level];
            let level_paths: Vec<usize> = (0..paths.len()).filter(|&p| paths[p].level == level).collect();
            let path_view = view(&layer.path);
            if level > 0 {
                // Mark: which pixels of the previous layer each path sees through its mirror.
                let prev = &t.layers[level - 1];
                let mark_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("mark"),
                    layout: &self.mark_layout,
                    entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view(&prev.ids)) }, wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view(&prev.path)) }],
                });
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("mark"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment { view: &path_view, depth_slice: None, resolve_target: None, ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store } })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &depth_view,
                        depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                        stencil_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0), store: wgpu::StoreOp::Store }),
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.mark_pipeline);
                pass.set_bind_group(1, &mark_group, &[]);
                for &p in &level_paths {
                    pass.set_bind_group(0, &draw_group, &[(p as u64 * DRAW_STRIDE) as u32]);
                    pass.set_stencil_reference(paths[p].stencil);
                    pass.draw(0..3, 0..1);
                    stats.draw_calls += 1;
                }
            }
            let ids_view = view(&layer.ids);
            let diffuse_view = view(&layer.diffuse);
            let clear = wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment { view: &ids_view, depth_slice: None, resolve_target: None, ops: clear }),
                    Some(wgpu::RenderPassColorAttachment { view: &diffuse_view, depth_slice: None, resolve_target: None, ops: clear }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: Some(wgpu::Operations { load: if level == 0 { wgpu::LoadOp::Clear(0) } else { wgpu::LoadOp::Load }, store: wgpu::StoreOp::Store }),
                }),
                timestamp_writes: if level == 0 { ts.map(|(qs, _, _)| wgpu::RenderPassTimestampWrites { query_set: qs, beginning_of_pass_write_index: Some(0), end_of_pass_write_index: None }) } else { None },
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(if level == 0 { &self.direct_pipeline } else { &self.reflected_pipeline });
            pass.set_vertex_buffer(0, self.scene.vertices.slice(..));
            pass.set_index_buffer(self.scene.indices.slice(..), wgpu::IndexFormat::Uint32);
            for &p in &level_paths {
                pass.set_bind_group(0, &draw_group, &[(p as u64 * DRAW_STRIDE) as u32]);
                pass.set_stencil_reference(paths[p].stencil);
                for &(first, count) in &ranges[p] {
                    pass.draw_indexed(first..first + count, 0, 0..1);
                    stats.draw_calls += 1;
                    if level == 0 {
                        stats.triangles_direct += (count / 3) as u64;
                    } else {
                        stats.triangles_reflected += (count / 3) as u64;
                    }
                }
            }
        }
        // Composite.
        let mut cu = CompositeUniform { background: self.background.extend(1.0).to_array(), params: [depth, self.mirrors.len() as u32, paths.len() as u32, 0], mirrors: [[0.0; 4]; 2 * MAX_MIRRORS], eyes: [[0.0; 4]; MAX_PATHS] };
        for (m, (plane, kr, _)) in self.mirrors.iter().enumerate() {
            cu.mirrors[2 * m] = plane.point.extend(*kr).to_array();
            cu.mirrors[2 * m + 1] = plane.normal.extend(0.0).to_array();
        }
        for (p, path) in paths.iter().enumerate() {
            cu.eyes[p] = path.eye.as_vec3().extend(1.0).to_array();
        }
        let comp_buffer = wgpu::util::DeviceExt::create_buffer_init(device, &wgpu::util::BufferInitDescriptor { label: Some("composite"), contents: bytemuck::bytes_of(&cu), usage: wgpu::BufferUsages::UNIFORM });
        let layer_views: Vec<[wgpu::TextureView; 3]> = (0..MAX_LAYERS).map(|k| { let l = &t.layers[k.min(levels - 1)]; [view(&l.ids), view(&l.diffuse), view(&l.path)] }).collect();
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: comp_buffer.as_entire_binding() }];
        for (k, v) in layer_views.iter().enumerate() {
            let k = k as u32;
            entries.push(wgpu::BindGroupEntry { binding: 1 + k, resource: wgpu::BindingResource::TextureView(&v[0]) });
            entries.push(wgpu::BindGroupEntry { binding: 6 + k, resource: wgpu::BindingResource::TextureView(&v[1]) });
            entries.push(wgpu::BindGroupEntry { binding: 11 + k, resource: wgpu::BindingResource::TextureView(&v[2]) });
        }
        let comp_group = device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("composite"), layout: &self.composite_layout, entries: &entries });
        {
            let color_view = view(&t.color);
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("composite"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment { view: &color_view, depth_slice: None, resolve_target: None, ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store } })],
                depth_stencil_attachment: None,
                timestamp_writes: ts.map(|(qs, _, _)| wgpu::RenderPassTimestampWrites { query_set: qs, beginning_of_pass_write_index: None, end_of_pass_write_index: Some(1) }),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.composite_pipeline);
            pass.set_bind_group(0, &comp_group, &[]);
            pass.draw(0..3, 0..1);
            stats.draw_calls += 1;
        }
        if let Some((qs, resolve, read)) = ts {
            enc.resolve_query_set(qs, 0..2, resolve, 0);
            enc.copy_buffer_to_buffer(resolve, 0, read, 0, 16);
        }
        self.ctx.queue.submit([enc.finish()]);
        self.ctx.wait();
        stats.wall_seconds = start.elapsed().as_secs_f64();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("frame on '{}' ({}): {e}", self.ctx.report.name, self.ctx.report.backend)));
        }
        if let Some((_, _, read)) = ts {
            let slice = read.slice(..);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            self.ctx.wait();
            if let Ok(data) = slice.get_mapped_range() {
                let v: &[u64] = bytemuck::cast_slice(&data);
                let ticks = v[1].saturating_sub(v[0]);
                stats.gpu_seconds = Some(ticks as f64 * self.ctx.queue.get_timestamp_period() as f64 * 1e-9);
            }
            read.unmap();
        }
        Ok(stats)
    }
}
