//! Encoding a planned raster frame into wgpu passes: targets, the per-frame index list of a
//! visible set, per-level mark and scene passes, the composite, timestamps.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::DMat4;

use super::plan::{
    bucket_sets, draw_uniforms, mirror_paths, DrawUniform, LevelPlan, MirrorPath, Plan, Scissor, MAX_LAYERS,
};
use super::{FrameMode, RasterMode, RasterStats, Renderer, VisibleSet};
use crate::error::{Error, Result};
use crate::geometry::{frustum_planes, Camera};
use crate::gpu::chunks::{runs_inside, IndexRun};
use crate::gpu::texture::{texture, view};
use crate::gpu::uniforms::{block_binding, block_offset, upload_blocks};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CompositeUniform {
    background: [f32; 4],
}

/// What one mirror path draws: index ranges, whether they index the frame's own list (a
/// visible set) or the scene's, and how many polygons they hold.
struct PathDraw {
    ranges: Vec<IndexRun>,
    frame_list: bool,
    polygons: u64,
}

pub(super) struct LayerTargets {
    pub(super) ids: wgpu::Texture,
    pub(super) diffuse: wgpu::Texture,
    path: wgpu::Texture,
}

/// Layer 0's diffuse target is also the frame's colour: the direct pass writes it composited as
/// if nothing were seen in any mirror, and the composite rewrites the mirror pixels from a copy.
pub(super) struct Targets {
    pub(super) size: (u32, u32),
    pub(super) layers: Vec<LayerTargets>,
    depth: wgpu::Texture,
    layer0_copy: wgpu::Texture,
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
            layer0_copy: texture(
                d,
                "layer0 copy",
                size,
                wgpu::TextureFormat::Rgba32Uint,
                wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::TEXTURE_BINDING,
            ),
        });
    }

    /// Visible sets as one per-frame index list, uploaded: per path its runs and how many
    /// polygons they hold. The direct view's set is split into its ordinary polygons and one
    /// run per mirror (each drawn with its level-1 path's stencil value).
    fn upload_visible_sets(&mut self, paths: &[MirrorPath], sets: &VisibleSet) -> Vec<Option<(Vec<IndexRun>, u32)>> {
        let mut frame_indices: Vec<u32> = Vec::new();
        let mut set_runs = vec![None; paths.len()];
        let buckets = bucket_sets(paths, sets, self.mirrors.len(), |id| self.scene.mirror_of(id));
        for (p, path_buckets) in buckets.into_iter().enumerate() {
            let Some(path_buckets) = path_buckets else { continue };
            let (mut runs, mut drawn) = (Vec::new(), 0);
            for (bucket, members) in path_buckets.into_iter().enumerate() {
                let first = frame_indices.len() as u32;
                drawn += self.scene.append_polygons(members, &mut frame_indices);
                runs.push(IndexRun { first, count: frame_indices.len() as u32 - first, mirror: bucket.checked_sub(1) });
            }
            set_runs[p] = Some((runs, drawn));
        }
        let bytes = (frame_indices.len() * 4).max(4) as u64;
        if self.frame_indices.as_ref().is_none_or(|b| b.size() < bytes) {
            let size = bytes.next_power_of_two().max(1 << 16);
            self.frame_indices = Some(self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("frame indices"),
                size,
                usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if !frame_indices.is_empty() {
            self.ctx.queue.write_buffer(self.frame_indices.as_ref().unwrap(), 0, bytemuck::cast_slice(&frame_indices));
        }
        set_runs
    }

    /// What a path without a visible set draws: the whole scene, or (`culls`) the chunks inside
    /// its (virtual) frustum and beyond its mirror, merged into runs of one mirror or none.
    fn scene_draw(&self, path: &MirrorPath, culls: bool, view_proj: DMat4) -> PathDraw {
        if !culls {
            return PathDraw {
                ranges: self.scene.runs.clone(),
                frame_list: false,
                polygons: self.scene.drawn_polygons as u64,
            };
        }
        let mut planes = frustum_planes(&(view_proj * path.unfold));
        if let Some(m) = path.mirror {
            planes.push(self.mirrors[m].plane.equation_f64());
        }
        let (ranges, polygons) = runs_inside(&self.scene.chunks, &planes);
        PathDraw { ranges, frame_list: false, polygons }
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
        let cu = CompositeUniform { background: self.background.extend(1.0).to_array() };
        let comp_buffer = wgpu::util::DeviceExt::create_buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("composite"),
                contents: bytemuck::bytes_of(&cu),
                usage: wgpu::BufferUsages::UNIFORM,
            },
        );
        let layer_views: Vec<[wgpu::TextureView; 2]> = (0..MAX_LAYERS)
            .map(|k| {
                let l = &t.layers[k.min(levels - 1)];
                [view(&l.ids), view(if k == 0 { &t.layer0_copy } else { &l.diffuse })]
            })
            .collect();
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: comp_buffer.as_entire_binding() }];
        for (k, v) in layer_views.iter().enumerate() {
            let k = k as u32;
            entries.push(wgpu::BindGroupEntry { binding: 1 + k, resource: wgpu::BindingResource::TextureView(&v[0]) });
            entries.push(wgpu::BindGroupEntry { binding: 6 + k, resource: wgpu::BindingResource::TextureView(&v[1]) });
        }
        let comp_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("composite"),
            layout: &self.pipelines.composite_bind_layout,
            entries: &entries,
        });
        let color_view = view(&t.layers[0].diffuse);
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("composite"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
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
        camera.validate().map_err(Error::Camera)?;
        let size = (camera.width, camera.height);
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
        let mut set_runs = match plan {
            Plan::Sets(sets) => self.upload_visible_sets(&paths, sets),
            Plan::Whole(_) => vec![None; paths.len()],
        };
        let device = &self.ctx.device;
        let t = self.targets.as_ref().unwrap();

        let draws = draw_uniforms(&self.mirrors, self.clip_epsilon, self.background, &paths, view_proj);
        let draw_buffer = upload_blocks(device, "draws", &draws);
        let draw_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("draws"),
            layout: &self.pipelines.draw_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: block_binding::<DrawUniform>(&draw_buffer) }],
        });

        let mode_name = match plan {
            Plan::Whole(RasterMode::Brute) => FrameMode::Brute,
            Plan::Whole(RasterMode::Frustum) => FrameMode::Frustum,
            Plan::Sets(_) => FrameMode::Overlay,
        };
        let mut stats = RasterStats {
            mode: mode_name,
            width: size.0,
            height: size.1,
            depth,
            mirror_paths: paths.len() - 1,
            ..Default::default()
        };
        // Draw ranges per path (merged runs of visible chunks, or the path's run of the frame's
        // index list), whether they index the frame's list, and the polygons they hold.
        let ranges: Vec<PathDraw> = paths
            .iter()
            .enumerate()
            .map(|(p, path)| match set_runs[p].take() {
                Some((runs, drawn)) => PathDraw { ranges: runs, frame_list: true, polygons: drawn as u64 },
                None => self.scene_draw(path, plan.culls(), view_proj),
            })
            .collect();

        // A clear value for an integer target is converted to the integer: f32 bits (< 2^32)
        // survive the f64 exactly.
        let bits = |v: f32| v.to_bits() as f64;
        let background_bits =
            wgpu::Color { r: bits(self.background.x), g: bits(self.background.y), b: bits(self.background.z), a: 0.0 };
        let start = Instant::now();
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        let depth_view = view(&t.depth);
        let ts = self.timestamps.as_ref();
        // Only pixels inside the level-1 paths' scissors can show a reflection; layer 0's
        // diffuse target (the frame's colour) already holds every other pixel composited.
        let layer0_copy_view = view(&t.layer0_copy);
        let layer0_group = (in_place && mirrors_in_sight).then(|| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("layer0 copy"),
                layout: &self.pipelines.layer0_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&layer0_copy_view),
                }],
            })
        });
        for level in 0..levels {
            let layer = &t.layers[level];
            let level_paths = LevelPlan::paths_of(&paths, level);
            let path_view = view(&layer.path);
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
                            resource: wgpu::BindingResource::TextureView(&view(&prev.ids)),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&view(&prev.path)),
                        },
                    ],
                });
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("mark"),
                    // No clear: the next level's mark reads a path id only where this level's
                    // ids show a mirror, which the stencil confines to pixels this pass marks.
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &path_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &depth_view,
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
                    if !bind_path(&mut pass, &paths[p], &draw_group, p) {
                        continue;
                    }
                    pass.draw(0..3, 0..1);
                    stats.draw_calls += 1;
                }
            }
            let ids_view = view(&layer.ids);
            // In place, the last layer's colour goes straight into the frame's colour.
            let diffuse_view = view(if level > 0 && in_place { &t.layers[0].diffuse } else { &layer.diffuse });
            let clear =
                wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &ids_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: clear,
                    }),
                    // Layer 0's diffuse is the frame's colour: the background where nothing is
                    // drawn. Deeper layers' are read only where their ids are non-zero.
                    Some(wgpu::RenderPassColorAttachment {
                        view: &diffuse_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: if level == 0 { wgpu::LoadOp::Clear(background_bits) } else { wgpu::LoadOp::Load },
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: Some(wgpu::Operations {
                        load: if level == 0 { wgpu::LoadOp::Clear(0) } else { wgpu::LoadOp::Load },
                        store: wgpu::StoreOp::Store,
                    }),
                }),
                timestamp_writes: ts.filter(|_| level == 0 || (level + 1 == levels && !composite)).map(|(qs, _, _)| {
                    wgpu::RenderPassTimestampWrites {
                        query_set: qs,
                        beginning_of_pass_write_index: (level == 0).then_some(0),
                        end_of_pass_write_index: (level + 1 == levels && !composite).then_some(1),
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
            let mut bound_frame_list = None;
            for &p in &level_paths {
                let PathDraw { ranges: path_ranges, frame_list, polygons } = &ranges[p];
                if bound_frame_list != Some(*frame_list) {
                    let buffer = if *frame_list { self.frame_indices.as_ref().unwrap() } else { &self.scene.indices };
                    pass.set_index_buffer(buffer.slice(..), wgpu::IndexFormat::Uint32);
                    bound_frame_list = Some(*frame_list);
                }
                if !bind_path(&mut pass, &paths[p], &draw_group, p) {
                    continue;
                }
                if level == 0 {
                    stats.polygons_direct += polygons;
                } else {
                    stats.polygons_reflected += polygons;
                }
                for &IndexRun { first, count, mirror } in path_ranges {
                    if count == 0 {
                        continue;
                    }
                    if level == 0 {
                        // The direct view marks each mirror's visible pixels with its level-1
                        // path's stencil value (0: everything else, and mirrors without a path).
                        pass.set_stencil_reference(mirror.map_or(0, |m| mirror_stencil[m]));
                    }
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
        if composite {
            stats.draw_calls += self.encode_composite(&mut enc, levels, mirror_bounds, &depth_view);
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
