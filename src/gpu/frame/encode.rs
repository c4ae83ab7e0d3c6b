//! Encoding a planned raster frame into wgpu passes: targets, each path's draw ranges (culled
//! clusters, a set's clusters or polygons) as indirect draws over the static index buffer,
//! per-level mark and scene passes, the composite, timestamps. The CPU's work per frame is in
//! proportion to the clusters tested and the ranges drawn, never to triangles.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::DMat4;

use super::occlusion::{self, Occlusion};
use super::plan::{
    bounding_scissor, draw_uniforms, mirror_paths, path_work, skip_unpaying_occlusion, DrawUniform, LevelPlan,
    MirrorPath, PathWork, Plan, Scissor, MAX_LAYERS,
};
use super::{FrameMode, OcclusionStats, PathFigures, RasterMode, RasterStats, Renderer, SetUnit, TIMESTAMPS};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::gpu::chunks::IndexRun;
use crate::gpu::texture::{texture, view};
use crate::gpu::uniforms::{block_binding, block_offset};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CompositeUniform {
    background: [f32; 4],
}

/// The composite pass's uniform block: the scene's background, fixed for a renderer, so it is
/// made once with it (a frame creates no buffer).
pub(super) fn composite_uniform(device: &wgpu::Device, background: glam::Vec3) -> wgpu::Buffer {
    let cu = CompositeUniform { background: background.extend(1.0).to_array() };
    wgpu::util::DeviceExt::create_buffer_init(
        device,
        &wgpu::util::BufferInitDescriptor {
            label: Some("composite"),
            contents: bytemuck::bytes_of(&cu),
            usage: wgpu::BufferUsages::UNIFORM,
        },
    )
}

/// What one mirror path draws — ranges of the scene's index buffer (in stencil order for the
/// direct view) and the clusters for the occlusion test — and the first of its ranges' indirect
/// draws in the frame's argument list.
struct PathDraw {
    work: PathWork,
    first_arg: u32,
}

/// Bytes of one indexed indirect draw's arguments.
const ARG_BYTES: u64 = std::mem::size_of::<wgpu::util::DrawIndexedIndirectArgs>() as u64;

/// A layer's targets and their views (made once with the targets, not per frame).
pub(super) struct LayerTargets {
    pub(super) ids: wgpu::Texture,
    pub(super) diffuse: wgpu::Texture,
    ids_view: wgpu::TextureView,
    diffuse_view: wgpu::TextureView,
    path_view: wgpu::TextureView,
}

impl LayerTargets {
    fn new(ids: wgpu::Texture, diffuse: wgpu::Texture, path: wgpu::Texture) -> LayerTargets {
        LayerTargets { ids_view: view(&ids), diffuse_view: view(&diffuse), path_view: view(&path), ids, diffuse }
    }
}

/// Layer 0's diffuse target is also the frame's colour: the direct pass writes it composited as
/// if nothing were seen in any mirror, and the composite rewrites the mirror pixels from a copy.
pub(super) struct Targets {
    pub(super) size: (u32, u32),
    pub(super) layers: Vec<LayerTargets>,
    depth_view: wgpu::TextureView,
    /// The depth aspect alone, which the occlusion test reads (where it can run).
    depth_sample_view: Option<wgpu::TextureView>,
    layer0_copy: wgpu::Texture,
    layer0_copy_view: wgpu::TextureView,
}

/// A new buffer (writable by the queue) for `bytes`, sized to a power of two of at least `min`,
/// where `current` is missing or too small; `None` where it holds them. Per-frame buffers grow
/// and are never shrunk, so a frame writes into them instead of creating one.
pub(super) fn grown(
    device: &wgpu::Device,
    current: Option<&wgpu::Buffer>,
    bytes: u64,
    min: u64,
    usage: wgpu::BufferUsages,
    label: &str,
) -> Option<wgpu::Buffer> {
    current.is_none_or(|b| b.size() < bytes).then(|| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.next_power_of_two().max(min),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    })
}

/// Scissors `pass` to path `p`'s pixels and binds its uniforms and stencil reference; `false`
/// (nothing bound) when the path covers no pixel.
fn bind_path(pass: &mut wgpu::RenderPass, path: &MirrorPath, draws: &wgpu::BindGroup, p: usize) -> bool {
    let (x, y, w, h) = path.scissor;
    if w == 0 || h == 0 {
        return false;
    }
    pass.set_scissor_rect(x, y, w, h);
    pass.set_bind_group(0, draws, &[block_offset::<DrawUniform>(p)]);
    pass.set_stencil_reference(path.stencil);
    true
}

impl Renderer {
    fn ensure_targets(&mut self, size: (u32, u32)) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let d = &self.ctx.device;
        let rt = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        let layers = (0..MAX_LAYERS)
            .map(|k| {
                LayerTargets::new(
                    texture(d, &format!("ids{k}"), size, wgpu::TextureFormat::Rg32Uint, rt),
                    texture(d, &format!("diffuse{k}"), size, wgpu::TextureFormat::Rgba32Uint, rt),
                    texture(d, &format!("path{k}"), size, wgpu::TextureFormat::R32Uint, rt),
                )
            })
            .collect();
        let sampled = occlusion::supported(&self.ctx);
        let depth_usage = if sampled {
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING
        } else {
            wgpu::TextureUsages::RENDER_ATTACHMENT
        };
        let depth = texture(d, "depth-stencil", size, self.ctx.depth_format, depth_usage);
        let depth_sample_view = sampled.then(|| {
            depth.create_view(&wgpu::TextureViewDescriptor {
                aspect: wgpu::TextureAspect::DepthOnly,
                ..Default::default()
            })
        });
        let layer0_copy = texture(
            d,
            "layer0 copy",
            size,
            wgpu::TextureFormat::Rgba32Uint,
            wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        self.targets = Some(Targets {
            size,
            layers,
            depth_view: view(&depth),
            depth_sample_view,
            layer0_copy_view: view(&layer0_copy),
            layer0_copy,
        });
    }

    /// Writes the frame's uniform blocks into the persistent block buffer (grown as needed, with
    /// its bind group): no buffer or bind group is created per frame.
    fn write_draw_blocks(&mut self, draws: &[DrawUniform]) {
        let bytes = std::mem::size_of_val(draws) as u64;
        let current = self.draw_blocks.as_ref().map(|(b, _)| b);
        let min = 8 * std::mem::size_of::<DrawUniform>() as u64;
        // The occlusion test reads the paths' blocks as one storage array.
        let usage = if occlusion::supported(&self.ctx) {
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE
        } else {
            wgpu::BufferUsages::UNIFORM
        };
        if let Some(buffer) = grown(&self.ctx.device, current, bytes, min, usage, "draws") {
            let group = self.ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("draws"),
                layout: &self.pipelines.draw_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: block_binding::<DrawUniform>(&buffer) }],
            });
            self.draw_blocks = Some((buffer, group));
        }
        let (buffer, _) = self.draw_blocks.as_ref().expect("allocated above");
        self.ctx.queue.write_buffer(buffer, 0, bytemuck::cast_slice(draws));
    }

    /// Every path's ranges, and their indirect arguments uploaded in path order (none where the
    /// adapter lacks indirect execution: the ranges are then drawn one call each).
    fn plan_draws(
        &mut self,
        paths: &[MirrorPath],
        plan: Plan,
        view_proj: DMat4,
        size: (u32, u32),
        levels: usize,
    ) -> (Vec<PathDraw>, u64, Vec<bool>) {
        let mut args: Vec<wgpu::util::DrawIndexedIndirectArgs> = Vec::new();
        let mut works: Vec<PathWork> =
            paths.iter().map(|path| path_work(&self.scene.draws, &self.mirrors, path, plan, view_proj, size)).collect();
        let min = self.occlusion_min_triangles_per_pixel;
        let skipped = skip_unpaying_occlusion(&mut works, paths, &self.scene.draws.chunks, levels, size, min);
        let draws: Vec<PathDraw> = works
            .into_iter()
            .map(|work| {
                let first_arg = args.len() as u32;
                args.extend(work.ranges.iter().map(|r| wgpu::util::DrawIndexedIndirectArgs {
                    index_count: r.count,
                    instance_count: 1,
                    first_index: r.first,
                    base_vertex: 0,
                    first_instance: 0,
                }));
                PathDraw { work, first_arg }
            })
            .collect();
        if !self.ctx.report.indirect || args.is_empty() {
            return (draws, 0, skipped);
        }
        let bytes = args.len() as u64 * ARG_BYTES;
        let usage = wgpu::BufferUsages::INDIRECT;
        if let Some(b) = grown(&self.ctx.device, self.indirect_args.as_ref(), bytes, 1 << 12, usage, "indirect draws") {
            self.indirect_args = Some(b);
        }
        let buffer = self.indirect_args.as_ref().expect("allocated above");
        self.ctx.queue.write_buffer(buffer, 0, bytemuck::cast_slice(&args));
        (draws, bytes, skipped)
    }

    /// A frame of more than one bounce: composites the mirror pixels inside `bounds` (the
    /// level-1 paths' scissors; every other pixel is already final) from the copy of layer 0 —
    /// the deepest level's marked pixels (its stencil) by the full composite, the others by the
    /// one above the deepest layer (an unmarked pixel shows nothing there; a missing layer is
    /// the background either way). CPU drivers run every pipeline's loads for every pixel it
    /// covers, so this keeps the composite off the pixels that see no mirror. Returns the draw
    /// calls.
    fn encode_composite(
        &self,
        enc: &mut wgpu::CommandEncoder,
        levels: usize,
        bounds: Scissor,
        depth_view: &wgpu::TextureView,
    ) -> u64 {
        let device = &self.ctx.device;
        let t = self.targets.as_ref().expect("targets exist once a frame is drawn");
        let (x, y, w, h) = bounds;
        let layer_views: Vec<[&wgpu::TextureView; 2]> = (0..MAX_LAYERS)
            .map(|k| {
                let l = &t.layers[k.min(levels - 1)];
                [&l.ids_view, if k == 0 { &t.layer0_copy_view } else { &l.diffuse_view }]
            })
            .collect();
        let mut entries =
            vec![wgpu::BindGroupEntry { binding: 0, resource: self.composite_uniform.as_entire_binding() }];
        for (k, v) in layer_views.iter().enumerate() {
            let k = k as u32;
            entries.push(wgpu::BindGroupEntry { binding: 1 + k, resource: wgpu::BindingResource::TextureView(v[0]) });
            entries.push(wgpu::BindGroupEntry { binding: 6 + k, resource: wgpu::BindingResource::TextureView(v[1]) });
        }
        let comp_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("composite"),
            layout: &self.pipelines.composite_bind_layout,
            entries: &entries,
        });
        let color_view = &t.layers[0].diffuse_view;
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("composite"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
            })],
            // Read-only: the deepest level's marks select the pipeline.
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth_view,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: self.timestamps.as_ref().map(|(qs, _, _)| wgpu::RenderPassTimestampWrites {
                query_set: qs,
                beginning_of_pass_write_index: None,
                end_of_pass_write_index: Some(1),
            }),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &comp_group, &[]);
        pass.set_scissor_rect(x, y, w, h);
        pass.set_stencil_reference(0);
        pass.set_pipeline(self.pipelines.built_composite(levels - 1, true));
        pass.draw(0..3, 0..1);
        pass.set_pipeline(self.pipelines.built_composite(levels - 2, false));
        pass.draw(0..3, 0..1);
        2
    }

    pub(super) fn draw_plan(&mut self, camera: &Camera, depth: u32, plan: Plan) -> Result<RasterStats> {
        if depth as usize >= MAX_LAYERS {
            return Err(Error::Param {
                field: "depth",
                message: format!("{depth}: the raster core draws at most {} bounces", MAX_LAYERS - 1),
            });
        }
        let cpu_start = Instant::now();
        camera.validate().map_err(Error::Camera)?;
        let size = (camera.width, camera.height);
        let occludes = plan.occludes();
        if occludes && self.occlusion.is_none() {
            let occlusion = Occlusion::new(&self.ctx, &self.scene.draws)?;
            if self.scene.corners.is_none() {
                return Err(super::occlusion::corners::too_large(self.scene.triangle_count, &self.ctx));
            }
            self.occlusion = Some(occlusion);
        }
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.ensure_targets(size);
        let view_proj = camera.view_projection_f64();
        let paths = mirror_paths(&self.mirrors, camera, depth as usize, plan, view_proj)?;
        // Only levels that have mirror paths are drawn, cleared and composited.
        let level_plan = LevelPlan::new(&paths, self.mirrors.len());
        let LevelPlan { levels, mirror_bounds, mirrors_in_sight, in_place, composite, ref mirror_stencil } = level_plan;
        // One-bounce frames composite in place (in the reflected pass).
        if levels > 2 {
            let (device, format) = (&self.ctx.device, self.ctx.depth_format);
            self.pipelines.composite(device, format, levels - 1, true);
            self.pipelines.composite(device, format, levels - 2, false);
        }
        self.drawn_levels = levels;
        let plan_start = Instant::now();
        let (ranges, arg_bytes, skipped) = self.plan_draws(&paths, plan, view_proj, size, levels);
        let plan_seconds = plan_start.elapsed().as_secs_f64();
        let draws = draw_uniforms(&self.mirrors, self.clip_epsilon, self.background, &paths, view_proj);
        self.write_draw_blocks(&draws);
        let occlusion_bytes = match (occludes, self.occlusion.as_mut()) {
            (true, Some(o)) => {
                let works: Vec<&PathWork> = ranges.iter().map(|d| &d.work).collect();
                o.prepare(
                    &self.ctx,
                    &paths,
                    &works,
                    &draws,
                    levels,
                    size,
                    self.occlusion_triangle_depth,
                    self.fault_occlusion_culls_all,
                )?
            }
            _ => 0,
        };
        let device = &self.ctx.device;
        let t = self.targets.as_ref().unwrap();
        let (draw_buffer, draw_group) = self.draw_blocks.as_ref().expect("written above");
        let occlusion = self.occlusion.as_ref().filter(|_| occludes);
        let occlusion_group = occlusion.map(|o| {
            let depth = t.depth_sample_view.as_ref().expect("the occlusion test runs only where depth is sampled");
            let corners = self.scene.corners.as_ref().expect("checked when the occlusion test was made");
            o.bind_group(device, depth, draw_buffer, &self.scene.indices, corners)
        });

        let mode_name = match plan {
            Plan::Whole(RasterMode::Brute) => FrameMode::Brute,
            Plan::Whole(RasterMode::Frustum) => FrameMode::Frustum,
            Plan::Whole(RasterMode::Occlusion) => FrameMode::Occlusion,
            Plan::Sets(sets) | Plan::OccludedSets(sets) if sets.unit == SetUnit::Polygons => FrameMode::Ideal,
            Plan::Sets(_) => FrameMode::Overlay,
            Plan::OccludedSets(_) => FrameMode::OverlayOcclusion,
        };
        let mut stats = RasterStats {
            mode: mode_name,
            width: size.0,
            height: size.1,
            depth,
            mirror_paths: paths.len() - 1,
            plan_seconds,
            upload_bytes: arg_bytes + occlusion_bytes + (draws.len() * std::mem::size_of::<DrawUniform>()) as u64,
            occlusion: occlusion.map(|o| OcclusionStats {
                history: if self.occlusion_warm { "previous frame" } else { "empty" },
                pyramid_levels: o.frame.pyramid_levels,
                pyramid_seconds: None,
                select_seconds: None,
                skipped: skipped.clone(),
                levels: Vec::new(),
            }),
            paths: paths
                .iter()
                .map(|p| {
                    let mut mirrors = Vec::new();
                    let mut q = p;
                    while let Some(m) = q.mirror {
                        mirrors.push(m);
                        q = &paths[q.parent];
                    }
                    mirrors.reverse();
                    PathFigures { level: p.level, mirrors, ..Default::default() }
                })
                .collect(),
            ..Default::default()
        };

        // A clear value for an integer target is converted to the integer: f32 bits (< 2^32)
        // survive the f64 exactly.
        let bits = |v: f32| v.to_bits() as f64;
        let background_bits =
            wgpu::Color { r: bits(self.background.x), g: bits(self.background.y), b: bits(self.background.z), a: 0.0 };
        let start = Instant::now();
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        if let Some(o) = occlusion {
            o.begin(&mut enc);
        }
        let depth_view = &t.depth_view;
        let ts = self.timestamps.as_ref();
        // Only pixels inside the level-1 paths' scissors can show a reflection; layer 0's
        // diffuse target (the frame's colour) already holds every other pixel composited.
        let layer0_copy_view = &t.layer0_copy_view;
        let layer0_group = (in_place && mirrors_in_sight).then(|| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("layer0 copy"),
                layout: &self.pipelines.layer0_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(layer0_copy_view),
                }],
            })
        });
        for level in 0..levels {
            let layer = &t.layers[level];
            let level_paths = LevelPlan::paths_of(&paths, level);
            let path_view = &layer.path_view;
            if level == 1 && mirrors_in_sight {
                // The colour is rewritten where mirrors are, reading layer 0 from this copy.
                let (x, y, w, h) = mirror_bounds;
                enc.copy_texture_to_texture(
                    wgpu::TexelCopyTextureInfo {
                        texture: &t.layers[0].diffuse,
                        mip_level: 0,
                        origin: wgpu::Origin3d { x, y, z: 0 },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyTextureInfo {
                        texture: &t.layer0_copy,
                        mip_level: 0,
                        origin: wgpu::Origin3d { x, y, z: 0 },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                );
            }
            // A one-bounce frame's level-1 marks are the direct pass's stencil values. Deeper
            // frames mark level 1 again for the path ids that level 2 reads.
            if level > 1 || (level == 1 && !in_place) {
                // Mark: which pixels of the previous layer each path sees through its mirror.
                let prev = &t.layers[level - 1];
                let mark_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("mark"),
                    layout: &self.pipelines.mark_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&prev.ids_view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&prev.path_view),
                        },
                    ],
                });
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("mark"),
                    // No clear: the next level's mark reads a path id only where this level's
                    // ids show a mirror, which the stencil confines to pixels this pass marks.
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: path_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: depth_view,
                        depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store }),
                        stencil_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(0),
                            store: wgpu::StoreOp::Store,
                        }),
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipelines.mark);
                pass.set_bind_group(1, &mark_group, &[]);
                for &p in &level_paths {
                    if !bind_path(&mut pass, &paths[p], draw_group, p) {
                        continue;
                    }
                    pass.draw(0..3, 0..1);
                    stats.draw_calls += 1;
                }
            }
            // With occlusion culling a level is drawn in two passes: last frame's visible
            // clusters, then (after the depth pyramid) the ones found visible now.
            let occluded = occlusion.zip(occlusion_group.as_ref()).filter(|(o, _)| o.has_level(level));
            if let Some((o, group)) = occluded {
                o.encode_select(&mut enc, group, level, 1, compute_timestamps(ts, level, 0));
            }
            let last_pass_of_frame = level + 1 == levels && !composite;
            let ids_view = &layer.ids_view;
            // In place, the last layer's colour goes straight into the frame's colour.
            let diffuse_view = if level > 0 && in_place { &t.layers[0].diffuse_view } else { &layer.diffuse_view };
            let scene_pass = |enc: &mut wgpu::CommandEncoder, first: bool, end_timestamp: bool| {
                fn load_or<V>(first: bool, clear: V) -> wgpu::LoadOp<V> {
                    if first {
                        wgpu::LoadOp::Clear(clear)
                    } else {
                        wgpu::LoadOp::Load
                    }
                }
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("scene"),
                    color_attachments: &[
                        Some(wgpu::RenderPassColorAttachment {
                            view: ids_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: load_or(first, wgpu::Color::TRANSPARENT),
                                store: wgpu::StoreOp::Store,
                            },
                        }),
                        // Layer 0's diffuse is the frame's colour: the background where nothing
                        // is drawn. Deeper layers' are read only where their ids are non-zero.
                        Some(wgpu::RenderPassColorAttachment {
                            view: diffuse_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: if level == 0 { load_or(first, background_bits) } else { wgpu::LoadOp::Load },
                                store: wgpu::StoreOp::Store,
                            },
                        }),
                    ],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: depth_view,
                        depth_ops: Some(wgpu::Operations { load: load_or(first, 0.0), store: wgpu::StoreOp::Store }),
                        stencil_ops: Some(wgpu::Operations {
                            load: if level == 0 { load_or(first, 0) } else { wgpu::LoadOp::Load },
                            store: wgpu::StoreOp::Store,
                        }),
                    }),
                    timestamp_writes: ts.filter(|_| (first && level == 0) || end_timestamp).map(|(qs, _, _)| {
                        wgpu::RenderPassTimestampWrites {
                            query_set: qs,
                            beginning_of_pass_write_index: (first && level == 0).then_some(0),
                            end_of_pass_write_index: end_timestamp.then_some(1),
                        }
                    }),
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(self.pipelines.scene(level, in_place, self.fault_skip_stencil_clip));
                if let (true, Some(group)) = (level > 0, &layer0_group) {
                    pass.set_bind_group(1, group, &[]);
                }
                pass.set_vertex_buffer(0, self.scene.vertices.slice(..));
                pass.set_index_buffer(self.scene.indices.slice(..), wgpu::IndexFormat::Uint32);
                // The encoder stays locked while the pass lives (checked by wgpu at run time).
                pass.forget_lifetime()
            };
            let mut pass = scene_pass(&mut enc, true, last_pass_of_frame && occluded.is_none());
            if let (true, Some(_)) = (level > 0, occluded) {
                // The pixels no path of this level draws become occluders for its pyramid.
                let (x, y, w, h) = bounding_scissor(level_paths.iter().map(|&p| paths[p].scissor));
                if w > 0 && h > 0 {
                    pass.set_pipeline(&self.pipelines.near_fill);
                    pass.set_bind_group(0, draw_group, &[0]);
                    pass.set_scissor_rect(x, y, w, h);
                    pass.set_stencil_reference(0);
                    pass.draw(0..3, 0..1);
                    stats.draw_calls += 1;
                    pass.set_pipeline(self.pipelines.scene(level, in_place, self.fault_skip_stencil_clip));
                }
            }
            for &p in &level_paths {
                let PathDraw { work, first_arg } = &ranges[p];
                let path_ranges = &work.ranges;
                if !bind_path(&mut pass, &paths[p], draw_group, p) {
                    continue;
                }
                if level == 0 {
                    stats.polygons_direct += work.polygons;
                } else {
                    stats.polygons_reflected += work.polygons;
                }
                let triangles: u64 = path_ranges.iter().map(|r| (r.count / 3) as u64).sum();
                stats.paths[p].polygons += work.polygons;
                stats.paths[p].triangles += triangles;
                if level == 0 {
                    stats.triangles_direct += triangles;
                } else {
                    stats.triangles_reflected += triangles;
                }
                stats.index_ranges += path_ranges.len() as u64;
                // The direct view marks each mirror's visible pixels with its level-1 path's
                // stencil value (0: everything else, and mirrors without a path): one group of
                // ranges per value, in stencil order. A reflection draws its ranges as one group.
                let stencil_of = |r: &IndexRun| if level == 0 { r.mirror.map_or(0, |m| mirror_stencil[m]) } else { 0 };
                let mut start = 0;
                while start < path_ranges.len() {
                    let stencil = stencil_of(&path_ranges[start]);
                    let end = start
                        + path_ranges[start..].iter().take_while(|r| level > 0 || stencil_of(r) == stencil).count();
                    if level == 0 {
                        pass.set_stencil_reference(stencil);
                    }
                    match self.indirect_args.as_ref().filter(|_| self.ctx.report.indirect) {
                        Some(args) => {
                            let offset = (*first_arg as u64 + start as u64) * ARG_BYTES;
                            pass.multi_draw_indexed_indirect(args, offset, (end - start) as u32);
                            stats.draw_calls += 1;
                        }
                        None => {
                            for r in &path_ranges[start..end] {
                                pass.draw_indexed(r.first..r.first + r.count, 0, 0..1);
                                stats.draw_calls += 1;
                            }
                        }
                    }
                    start = end;
                }
            }
            if let Some((o, group)) = occluded {
                stats.draw_calls += draw_occluded(&mut pass, o, &paths, draw_group, level, 1);
                drop(pass);
                o.encode_pyramid(&mut enc, group, size, compute_timestamps(ts, level, 1));
                o.encode_select(&mut enc, group, level, 2, compute_timestamps(ts, level, 2));
                let mut pass = scene_pass(&mut enc, false, last_pass_of_frame);
                stats.draw_calls += draw_occluded(&mut pass, o, &paths, draw_group, level, 2);
            }
        }
        if composite {
            stats.draw_calls += self.encode_composite(&mut enc, levels, mirror_bounds, depth_view);
        }
        if let Some((qs, resolve, read)) = ts {
            enc.resolve_query_set(qs, 0..TIMESTAMPS, resolve, 0);
            enc.copy_buffer_to_buffer(resolve, 0, read, 0, 8 * TIMESTAMPS as u64);
        }
        if occludes {
            if let Some(o) = self.occlusion.as_mut() {
                o.end(&mut enc);
            }
        }
        let commands = enc.finish();
        // Before the submission: a GL queue replays the commands on the submitting thread, and on
        // a CPU driver that is the rasterisation itself, which `gpu_seconds` measures.
        stats.cpu_seconds = cpu_start.elapsed().as_secs_f64();
        self.ctx.queue.submit([commands]);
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
                let seconds = |ticks: u64| ticks as f64 * self.ctx.queue.get_timestamp_period() as f64 * 1e-9;
                // The pairs of the occlusion passes this frame ran (phase 1's selection of level 0
                // comes before the first scene pass, so the frame starts at the earliest).
                let pairs: Vec<(usize, usize)> = match (stats.occlusion.as_ref(), self.occlusion.as_ref()) {
                    (Some(_), Some(o)) => (0..levels)
                        .filter(|&level| o.has_level(level))
                        .flat_map(|level| (0..3).map(move |k| (k, 2 + 2 * (3 * level + k))))
                        .collect(),
                    _ => Vec::new(),
                };
                let start = pairs.iter().map(|&(_, i)| v[i]).fold(v[0], u64::min);
                stats.gpu_seconds = Some(seconds(v[1].saturating_sub(start)));
                if let Some(report) = stats.occlusion.as_mut() {
                    let of = |pyramid: bool| {
                        let ticks = pairs.iter().filter(|&&(k, _)| (k == 1) == pyramid);
                        seconds(ticks.map(|&(_, i)| v[i + 1].saturating_sub(v[i])).sum())
                    };
                    (report.pyramid_seconds, report.select_seconds) = (Some(of(true)), Some(of(false)));
                }
            }
            read.unmap();
        }
        if let (Some(o), Some(report)) = (self.occlusion.as_ref().filter(|_| occludes), stats.occlusion.as_mut()) {
            // Read after the frame's clock: the figures are the report's, not the frame's work.
            let per_path;
            (report.levels, per_path) = o.read_counts(&self.ctx)?;
            for (p, polygons, triangles) in per_path {
                stats.paths[p].polygons += polygons;
                stats.paths[p].triangles += triangles;
            }
            for (level, counts) in report.levels.iter().enumerate() {
                if level == 0 {
                    stats.polygons_direct += counts.polygons;
                    stats.triangles_direct += counts.triangles;
                } else {
                    stats.polygons_reflected += counts.polygons;
                    stats.triangles_reflected += counts.triangles;
                }
            }
            self.occlusion_warm = true;
        }
        Ok(stats)
    }
}

/// The timestamp pair of occlusion compute pass `k` (0: phase 1's selection, 1: the pyramid,
/// 2: phase 2's selection) of `level`.
fn compute_timestamps(
    ts: Option<&(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
    level: usize,
    k: usize,
) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
    let first = (2 + 2 * (3 * level + k)) as u32;
    ts.map(|(qs, _, _)| wgpu::ComputePassTimestampWrites {
        query_set: qs,
        beginning_of_pass_write_index: Some(first),
        end_of_pass_write_index: Some(first + 1),
    })
}

/// Draws phase `phase`'s occlusion-culled lists of `level`'s paths into `pass`; returns the
/// draw calls.
fn draw_occluded(
    pass: &mut wgpu::RenderPass,
    occlusion: &Occlusion,
    paths: &[MirrorPath],
    draws: &wgpu::BindGroup,
    level: usize,
    phase: u32,
) -> u64 {
    let mut calls = 0;
    for (segment, p) in occlusion.segments(level) {
        if bind_path(pass, &paths[p], draws, p) {
            occlusion.draw(pass, level, phase, segment);
            calls += 1;
        }
    }
    calls
}
