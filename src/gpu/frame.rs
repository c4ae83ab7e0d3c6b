//! Raster frames: the direct view, then for each mirror path (a chain of mirrors seen in one
//! another) a stencil mark from the previous layer's ID buffer and the whole scene drawn
//! through the path's reflection transform, clipped beyond the last mirror's plane; then the
//! composite `L = (1 − k_r)·D + k_r·L_reflected`.
//!
//! Clip beyond the mirror plane against the plane with the tracer's `mirror_clip_epsilon`, not
//! with an oblique near plane, because that keeps the reversed-Z depth precision: by clip
//! distances where the adapter has them (CLIP_DISTANCES; the fragment shader then has no
//! `discard` and the stencil test stays early), else by a fragment-shader `discard`.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec3, Vec3};
use serde::Serialize;

use super::context::GpuContext;
use super::readback::read_texture_layer;
use super::upload::{GpuScene, GpuVertex, IndexRun};
use crate::error::{Error, Result};
use crate::geometry::{box_outside, frustum_planes, Camera};
use crate::tracer::Frame;
use crate::world::World;

/// Most ID layers (direct + bounces) the raster core draws.
pub const MAX_LAYERS: usize = 5;
const MAX_MIRRORS: usize = 64;
const MAX_PATHS: usize = 512;
const DRAW_STRIDE: u64 = 512;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RasterMode {
    /// Everything, every mirror path.
    Brute,
    /// The same, with per-chunk frustum culling of direct and reflected draws and mirrors
    /// outside the (virtual) frustum skipped.
    Frustum,
}

/// Polygons chosen by the caller (the walkthrough's PVS), drawn instead of the whole scene in
/// the direct view and through the first bounce; deeper bounces are frustum-culled.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VisibleSet {
    /// Polygons drawn in the direct view (1-based ids, ascending).
    pub direct: Vec<u32>,
    /// Per mirror to reflect in: the polygons drawn through it (ascending). A mirror not listed
    /// gets no reflection pass at all.
    pub reflected: Vec<(usize, Vec<u32>)>,
}

/// What one frame draws.
#[derive(Clone, Copy)]
enum Plan<'a> {
    Whole(RasterMode),
    Sets(&'a VisibleSet),
}

impl Plan<'_> {
    fn culls(&self) -> bool {
        !matches!(self, Plan::Whole(RasterMode::Brute))
    }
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
    /// Polygons submitted in the direct view and through mirrors (each path counts its own).
    pub polygons_direct: u64,
    pub polygons_reflected: u64,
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
    /// Per mirror, its reflectance where the path's eye is in front of it, else 0 (a mirror
    /// seen from behind is an ordinary surface).
    mirror_reflectance: [[f32; 4]; MAX_MIRRORS / 4],
    /// The scene's background (the direct pass writes layer 0 already composited).
    background: [f32; 4],
    _pad: [f32; 36],
}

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
    /// Pixels the path can cover: the bounds of its mirror's projected rectangle (the whole
    /// frame for the direct view and where the rectangle reaches behind the eye).
    scissor: (u32, u32, u32, u32),
}

struct LayerTargets {
    ids: wgpu::Texture,
    diffuse: wgpu::Texture,
    path: wgpu::Texture,
}

/// Layer 0's diffuse target is also the frame's colour: the direct pass writes it composited as
/// if nothing were seen in any mirror, and the composite rewrites the mirror pixels from a copy.
struct Targets {
    size: (u32, u32),
    layers: Vec<LayerTargets>,
    depth: wgpu::Texture,
    layer0_copy: wgpu::Texture,
}

pub struct Renderer {
    pub ctx: GpuContext,
    pub scene: GpuScene,
    direct_pipeline: wgpu::RenderPipeline,
    reflected_pipeline: wgpu::RenderPipeline,
    /// The reflected pass without the stencil test: a deliberate fault for verification tests.
    unclipped_pipeline: wgpu::RenderPipeline,
    /// The last layer of a one-bounce frame, composited in place into the colour (and its
    /// unclipped fault twin).
    in_place_pipeline: wgpu::RenderPipeline,
    unclipped_in_place_pipeline: wgpu::RenderPipeline,
    layer0_layout: wgpu::BindGroupLayout,
    /// Test-only fault: draw reflections without the stencil clip (verification must flag it).
    pub fault_skip_stencil_clip: bool,
    mark_pipeline: wgpu::RenderPipeline,
    /// Per frame depth, the composite unrolled over its layers, for pixels the deepest mark
    /// left unmarked (stencil 0) and marked ones (built when first needed).
    composite_pipelines: Vec<[Option<wgpu::RenderPipeline>; 2]>,
    composite_pipeline_layout: wgpu::PipelineLayout,
    draw_layout: wgpu::BindGroupLayout,
    mark_layout: wgpu::BindGroupLayout,
    composite_layout: wgpu::BindGroupLayout,
    targets: Option<Targets>,
    mirrors: Vec<(crate::geometry::Plane, f32, crate::geometry::Rect3)>,
    background: Vec3,
    clip_epsilon: f32,
    timestamps: Option<(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
    /// Per-frame index lists of visible sets (grown as needed, never shrunk).
    frame_indices: Option<wgpu::Buffer>,
    /// ID layers the last frame drew (levels without mirror paths are skipped).
    drawn_levels: usize,
}

/// A single-sample 2-D texture (shared by the raster core and the bake's ID source).
pub fn texture(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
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

/// Conservative pixel bounds (x, y, w, h) of the projection of `corners`; the whole frame if
/// any corner is not in front of the eye.
fn projected_bounds(clip: &DMat4, corners: &[Vec3; 4], width: u32, height: u32) -> (u32, u32, u32, u32) {
    let (mut lo, mut hi) = (glam::DVec2::splat(f64::INFINITY), glam::DVec2::splat(f64::NEG_INFINITY));
    for c in corners {
        let p = *clip * c.as_dvec3().extend(1.0);
        if p.w <= 1e-9 {
            return (0, 0, width, height);
        }
        let ndc = glam::DVec2::new(p.x / p.w, p.y / p.w);
        lo = lo.min(ndc);
        hi = hi.max(ndc);
    }
    // NDC y is up, pixel y is down; one pixel of margin for rounding.
    let (w, h) = (width as f64, height as f64);
    let x0 = ((lo.x + 1.0) * 0.5 * w - 1.0).floor().clamp(0.0, w);
    let x1 = ((hi.x + 1.0) * 0.5 * w + 1.0).ceil().clamp(0.0, w);
    let y0 = ((1.0 - hi.y) * 0.5 * h - 1.0).floor().clamp(0.0, h);
    let y1 = ((1.0 - lo.y) * 0.5 * h + 1.0).ceil().clamp(0.0, h);
    (x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32)
}

/// The smallest rectangle holding every non-empty rectangle of `rects` ((0, 0, 0, 0) for none).
fn bounding_scissor(rects: impl Iterator<Item = (u32, u32, u32, u32)>) -> (u32, u32, u32, u32) {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for (x, y, w, h) in rects.filter(|r| r.2 > 0 && r.3 > 0) {
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + w), y1.max(y + h));
    }
    if x1 == 0 {
        (0, 0, 0, 0)
    } else {
        (x0, y0, x1 - x0, y1 - y0)
    }
}

fn intersect_scissor(a: (u32, u32, u32, u32), b: (u32, u32, u32, u32)) -> (u32, u32, u32, u32) {
    let (x0, y0) = (a.0.max(b.0), a.1.max(b.1));
    let (x1, y1) = ((a.0 + a.2).min(b.0 + b.2), (a.1 + a.3).min(b.1 + b.3));
    (x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0))
}

/// Scissors `pass` to path `p`'s pixels and binds its uniforms and stencil reference; `false`
/// (nothing bound) when the path covers no pixel.
fn bind_path(pass: &mut wgpu::RenderPass, path: &MirrorPath, draws: &wgpu::BindGroup, p: usize) -> bool {
    let (x, y, w, h) = path.scissor;
    if w == 0 || h == 0 {
        return false;
    }
    pass.set_scissor_rect(x, y, w, h);
    pass.set_bind_group(0, draws, &[(p as u64 * DRAW_STRIDE) as u32]);
    pass.set_stencil_reference(path.stencil);
    true
}

fn mat_f32(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

impl Renderer {
    pub fn new(ctx: GpuContext, world: &World) -> Result<Renderer> {
        let scene = &world.scene;
        if scene.mirrors.len() > MAX_MIRRORS {
            return Err(Error::Gpu(format!(
                "scene '{}' has {} mirrors; the raster core supports {MAX_MIRRORS}",
                scene.name,
                scene.mirrors.len()
            )));
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let gpu_scene = GpuScene::upload(device, world);
        let clip_distances = ctx.report.clip_distances;
        // blend.wgsl is shared with the composite; an `enable` must come first.
        let (blend, scene_wgsl) = (include_str!("blend.wgsl"), include_str!("scene.wgsl"));
        let scene_source = if clip_distances {
            format!("enable clip_distances;\n{blend}\n{scene_wgsl}\n{}", include_str!("scene_clip_distances.wgsl"))
        } else {
            format!("{blend}\n{scene_wgsl}")
        };
        let scene_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(scene_source.into()),
        });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64),
                },
                count: None,
            }],
        });
        let tex_entry = |binding: u32, sample_type: wgpu::TextureSampleType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let mark_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mark"),
            entries: &[tex_entry(0, wgpu::TextureSampleType::Uint), tex_entry(1, wgpu::TextureSampleType::Uint)],
        });
        let mut comp_entries = vec![wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }];
        for k in 0..MAX_LAYERS as u32 {
            comp_entries.push(tex_entry(1 + k, wgpu::TextureSampleType::Uint));
            comp_entries.push(tex_entry(6 + k, wgpu::TextureSampleType::Uint));
        }
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("composite"),
            entries: &comp_entries,
        });
        let layer0_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("layer0 copy"),
            entries: &[tex_entry(2, wgpu::TextureSampleType::Uint)],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&draw_layout)],
            immediate_size: 0,
        });
        let in_place_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("reflected in place"),
            bind_group_layouts: &[Some(&draw_layout), Some(&layer0_layout)],
            immediate_size: 0,
        });
        let mark_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mark"),
            bind_group_layouts: &[Some(&draw_layout), Some(&mark_layout)],
            immediate_size: 0,
        });
        let comp_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("composite"),
            bind_group_layouts: &[Some(&composite_layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32x2],
        };
        let stencil_face = |compare, pass_op| wgpu::StencilFaceState {
            compare,
            fail_op: wgpu::StencilOperation::Keep,
            depth_fail_op: wgpu::StencilOperation::Keep,
            pass_op,
        };
        let depth_state = |depth_write: bool, depth_compare, compare, pass_op| wgpu::DepthStencilState {
            format: ctx.depth_format,
            depth_write_enabled: Some(depth_write),
            depth_compare: Some(depth_compare),
            stencil: wgpu::StencilState {
                front: stencil_face(compare, pass_op),
                back: stencil_face(compare, pass_op),
                read_mask: 0xff,
                write_mask: 0xff,
            },
            bias: Default::default(),
        };
        let scene_targets = [
            Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rg32Uint)),
            Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rgba32Uint)),
        ];
        let scene_pipeline = |label: &str,
                              layout: &wgpu::PipelineLayout,
                              stencil_compare,
                              stencil_pass,
                              (vertex_entry, fragment_entry): (&str, &str)| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &scene_shader,
                    entry_point: Some(vertex_entry),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                // No culling: mirrored draws flip winding, and the scenes are not closed.
                primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                depth_stencil: Some(depth_state(true, wgpu::CompareFunction::Greater, stencil_compare, stencil_pass)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &scene_shader,
                    entry_point: Some(fragment_entry),
                    compilation_options: Default::default(),
                    targets: &scene_targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // The direct view clips nothing: a fragment shader without `discard` keeps early depth
        // testing (CPU drivers shade every covered fragment otherwise).
        let direct_pipeline = scene_pipeline(
            "direct",
            &scene_layout,
            wgpu::CompareFunction::Always,
            wgpu::StencilOperation::Replace,
            ("vs_main", "fs_direct"),
        );
        // Reflected passes: clip distances where the adapter has them (the stencil test stays
        // early), else `discard`.
        let (reflected_entries, in_place_entries) = if clip_distances {
            (("vs_clipped", "fs_clipped"), ("vs_clipped", "fs_clipped_in_place"))
        } else {
            (("vs_main", "fs_main"), ("vs_main", "fs_in_place"))
        };
        let reflected_pipeline = scene_pipeline(
            "reflected",
            &scene_layout,
            wgpu::CompareFunction::Equal,
            wgpu::StencilOperation::Keep,
            reflected_entries,
        );
        let unclipped_pipeline = scene_pipeline(
            "reflected-unclipped",
            &scene_layout,
            wgpu::CompareFunction::Always,
            wgpu::StencilOperation::Keep,
            reflected_entries,
        );
        let in_place_pipeline = scene_pipeline(
            "reflected in place",
            &in_place_layout,
            wgpu::CompareFunction::Equal,
            wgpu::StencilOperation::Keep,
            in_place_entries,
        );
        let unclipped_in_place_pipeline = scene_pipeline(
            "reflected in place, unclipped",
            &in_place_layout,
            wgpu::CompareFunction::Always,
            wgpu::StencilOperation::Keep,
            in_place_entries,
        );
        let mark_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mark"),
            layout: Some(&mark_pl),
            vertex: wgpu::VertexState {
                module: &scene_shader,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(depth_state(
                false,
                wgpu::CompareFunction::Always,
                wgpu::CompareFunction::Always,
                wgpu::StencilOperation::Replace,
            )),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &scene_shader,
                entry_point: Some("fs_mark"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::R32Uint))],
            }),
            multiview_mask: None,
            cache: None,
        });
        let timestamps = ctx.report.timestamps.then(|| {
            let qs = device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("frame time"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            });
            let resolve = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ts resolve"),
                size: 16,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let read = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ts read"),
                size: 16,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            (qs, resolve, read)
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "creating the raster pipelines on '{}' ({}): {e}",
                ctx.report.name, ctx.report.backend
            )));
        }
        Ok(Renderer {
            scene: gpu_scene,
            direct_pipeline,
            reflected_pipeline,
            unclipped_pipeline,
            in_place_pipeline,
            unclipped_in_place_pipeline,
            layer0_layout,
            fault_skip_stencil_clip: false,
            mark_pipeline,
            composite_pipelines: vec![[None, None]; MAX_LAYERS],
            composite_pipeline_layout: comp_pl,
            draw_layout,
            mark_layout,
            composite_layout,
            targets: None,
            mirrors: scene.mirrors.iter().map(|m| (m.plane, m.reflectance, m.rect)).collect(),
            background: scene.shading.background,
            clip_epsilon: scene.mirror_clip_epsilon(),
            timestamps,
            frame_indices: None,
            drawn_levels: 0,
            ctx,
        })
    }

    /// The composite over layers 0..=`depth`: composite.wgsl with one binding pair and one step
    /// per layer, for the pixels whose stencil is non-zero (`marked`) or zero.
    fn composite_pipeline(&mut self, depth: usize, marked: bool) -> &wgpu::RenderPipeline {
        if self.composite_pipelines[depth][marked as usize].is_none() {
            let mut bindings = String::new();
            let mut layers = String::new();
            for k in 0..=depth {
                bindings += &format!("@group(0) @binding({}) var ids{k}: texture_2d<u32>;\n@group(0) @binding({}) var dif{k}: texture_2d<u32>;\n", 1 + k, 6 + k);
                let step = if k == 0 { "step_composited" } else { "step" };
                layers += &format!("    a = {step}(a, textureLoad(ids{k}, px, 0).x, textureLoad(dif{k}, px, 0));\n");
            }
            let source = format!(
                "{}\n{}",
                include_str!("blend.wgsl"),
                include_str!("composite.wgsl").replace("//@BINDINGS", &bindings).replace("//@LAYERS", &layers)
            );
            let device = &self.ctx.device;
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("composite.wgsl"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            let compare = if marked { wgpu::CompareFunction::NotEqual } else { wgpu::CompareFunction::Equal };
            let test = wgpu::StencilFaceState {
                compare,
                fail_op: wgpu::StencilOperation::Keep,
                depth_fail_op: wgpu::StencilOperation::Keep,
                pass_op: wgpu::StencilOperation::Keep,
            };
            let depth_stencil = wgpu::DepthStencilState {
                format: self.ctx.depth_format,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState { front: test, back: test, read_mask: 0xff, write_mask: 0 },
                bias: Default::default(),
            };
            self.composite_pipelines[depth][marked as usize] =
                Some(device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("composite"),
                    layout: Some(&self.composite_pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs_fullscreen"),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    primitive: Default::default(),
                    depth_stencil: Some(depth_stencil),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs_composite"),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::Rgba32Uint))],
                    }),
                    multiview_mask: None,
                    cache: None,
                }));
        }
        self.composite_pipelines[depth][marked as usize].as_ref().unwrap()
    }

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

    /// The mirror paths to draw, level by level (path 0 is the direct view).
    fn mirror_paths(&self, camera: &Camera, depth: usize, plan: Plan, view_proj: DMat4) -> Result<Vec<MirrorPath>> {
        let full = (0, 0, camera.width, camera.height);
        let mut paths = vec![MirrorPath {
            parent: 0,
            mirror: None,
            level: 0,
            unfold: DMat4::IDENTITY,
            eye: camera.eye.as_dvec3(),
            stencil: 0,
            scissor: full,
        }];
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
                    if plane.signed_distance_f64(parent.eye) <= 0.0 {
                        continue;
                    }
                    if let (Plan::Sets(sets), 1) = (plan, level) {
                        if !sets.reflected.iter().any(|(rm, _)| *rm == m) {
                            continue;
                        }
                    }
                    if plan.culls() {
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
                    let scissor = intersect_scissor(
                        projected_bounds(&(view_proj * parent.unfold), &rect.corners(), camera.width, camera.height),
                        parent.scissor,
                    );
                    paths.push(MirrorPath {
                        parent: q,
                        mirror: Some(m),
                        level,
                        unfold: parent.unfold * r,
                        eye: r.transform_point3(parent.eye),
                        stencil,
                        scissor,
                    });
                }
            }
            level_start = level_end;
        }
        if paths.len() > MAX_PATHS {
            return Err(Error::Gpu(format!(
                "{} mirror paths exceed the raster core's {MAX_PATHS}: lower --depth",
                paths.len()
            )));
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
            // Levels without mirror paths were not drawn: nothing is seen there.
            if k >= self.drawn_levels {
                ids.push(vec![0; n]);
                continue;
            }
            let bytes = read_texture_layer(&self.ctx, &t.layers[k].ids, 0, 8)?;
            let v: &[u32] = bytemuck::cast_slice(&bytes);
            ids.push((0..n).map(|i| v[2 * i]).collect::<Vec<u32>>());
        }
        let cbytes = read_texture_layer(&self.ctx, &t.layers[0].diffuse, 0, 16)?;
        let c: &[f32] = bytemuck::cast_slice(&cbytes);
        let color = (0..n).map(|i| Vec3::new(c[4 * i], c[4 * i + 1], c[4 * i + 2])).collect();
        Ok(Frame { width: size.0, height: size.1, color, ids })
    }

    /// Draws `camera` with up to `depth` bounces and waits for the GPU; no readback.
    pub fn draw(&mut self, camera: &Camera, depth: u32, mode: RasterMode) -> Result<RasterStats> {
        self.draw_plan(camera, depth, Plan::Whole(mode))
    }

    /// Draws only `sets` in the direct view and through the first bounce (deeper bounces
    /// frustum-culled), and waits for the GPU; no readback.
    pub fn draw_visible(&mut self, camera: &Camera, depth: u32, sets: &VisibleSet) -> Result<RasterStats> {
        self.draw_plan(camera, depth, Plan::Sets(sets))
    }

    /// Visible sets as one per-frame index list, uploaded: per path its runs and how many
    /// polygons they hold. The direct view's set is split into its ordinary polygons and one
    /// run per mirror (each drawn with its level-1 path's stencil value).
    fn upload_visible_sets(&mut self, paths: &[MirrorPath], sets: &VisibleSet) -> Vec<Option<(Vec<IndexRun>, u32)>> {
        let mut frame_indices: Vec<u32> = Vec::new();
        let mut set_runs = vec![None; paths.len()];
        for (p, path) in paths.iter().enumerate() {
            let polygons = match (path.level, path.mirror) {
                (0, _) => &sets.direct,
                (1, Some(m)) => match sets.reflected.iter().find(|(rm, _)| *rm == m) {
                    Some((_, v)) => v,
                    None => continue,
                },
                _ => continue,
            };
            // Bucket 0: ordinary polygons (and every polygon of a reflected set); m + 1: mirror m's.
            let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); if path.level == 0 { self.mirrors.len() + 1 } else { 1 }];
            for &id in polygons {
                let bucket = if path.level == 0 { self.scene.mirror_of(id).map_or(0, |m| m + 1) } else { 0 };
                buckets[bucket].push(id);
            }
            let (mut runs, mut drawn) = (Vec::new(), 0);
            for (bucket, members) in buckets.into_iter().enumerate() {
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

    /// One uniform block per path (written at `DRAW_STRIDE` offsets).
    fn draw_uniforms(&self, paths: &[MirrorPath], view_proj: DMat4) -> Vec<DrawUniform> {
        paths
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
                let mut mirror_reflectance = [[0.0; 4]; MAX_MIRRORS / 4];
                for (m, (plane, kr, _)) in self.mirrors.iter().enumerate() {
                    // The front-side rule of `mirror_paths`.
                    if plane.signed_distance_f64(path.eye) > 0.0 {
                        mirror_reflectance[m / 4][m % 4] = *kr;
                    }
                }
                DrawUniform {
                    clip_from_world: mat_f32(view_proj * path.unfold),
                    clip_plane,
                    params: [path.parent as u32, mirror_plus_one, p as u32, path.level as u32],
                    mirror_reflectance,
                    background: self.background.extend(0.0).to_array(),
                    _pad: [0.0; 36],
                }
            })
            .collect()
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
            planes.push(self.mirrors[m].0.equation_f64());
        }
        let mut out: Vec<IndexRun> = Vec::new();
        let mut polygons = 0u64;
        for c in &self.scene.chunks {
            if box_outside(&planes, &c.bounds) {
                continue;
            }
            polygons += c.polygons as u64;
            match out.last_mut() {
                Some(r) if r.first + r.count == c.first_index && r.mirror == c.mirror => r.count += c.index_count,
                _ => out.push(IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror }),
            }
        }
        PathDraw { ranges: out, frame_list: false, polygons }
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
        bounds: (u32, u32, u32, u32),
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
            layout: &self.composite_layout,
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
        pass.set_pipeline(self.composite_pipelines[levels - 1][1].as_ref().expect("built in draw_plan"));
        pass.draw(0..3, 0..1);
        pass.set_pipeline(self.composite_pipelines[levels - 2][0].as_ref().expect("built in draw_plan"));
        pass.draw(0..3, 0..1);
        2
    }

    fn draw_plan(&mut self, camera: &Camera, depth: u32, plan: Plan) -> Result<RasterStats> {
        if depth as usize >= MAX_LAYERS {
            return Err(Error::Usage(format!(
                "--depth {depth}: the raster core draws at most {} bounces",
                MAX_LAYERS - 1
            )));
        }
        camera.validate().map_err(Error::Usage)?;
        let size = (camera.width, camera.height);
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.ensure_targets(size);
        let view_proj = camera.view_projection_f64();
        let paths = self.mirror_paths(camera, depth as usize, plan, view_proj)?;
        // Only levels that have mirror paths are drawn, cleared and composited.
        let levels = 1 + paths.iter().map(|p| p.level).max().unwrap_or(0);
        // One-bounce frames composite in place (in the reflected pass).
        if levels > 2 {
            self.composite_pipeline(levels - 1, true);
            self.composite_pipeline(levels - 2, false);
        }
        self.drawn_levels = levels;
        let mut set_runs = match plan {
            Plan::Sets(sets) => self.upload_visible_sets(&paths, sets),
            Plan::Whole(_) => vec![None; paths.len()],
        };
        let device = &self.ctx.device;
        let t = self.targets.as_ref().unwrap();

        let draws = self.draw_uniforms(&paths, view_proj);
        let draw_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("draws"),
            size: DRAW_STRIDE * draws.len() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.ctx.queue.write_buffer(&draw_buffer, 0, bytemuck::cast_slice(&draws));
        let draw_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("draws"),
            layout: &self.draw_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &draw_buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64),
                }),
            }],
        });

        let mode_name = match plan {
            Plan::Whole(mode) => format!("{mode:?}").to_lowercase(),
            Plan::Sets(_) => "overlay".to_string(),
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
        let mirror_bounds = bounding_scissor(paths.iter().filter(|p| p.level == 1).map(|p| p.scissor));
        let mirrors_in_sight = levels > 1 && mirror_bounds.2 > 0 && mirror_bounds.3 > 0;
        // One bounce (the paper's frames): the reflected pass composites into the colour itself.
        let in_place = levels == 2;
        let composite = mirrors_in_sight && !in_place;
        // Level-1 stencil values per mirror, written by the direct pass (the nearest fragment
        // writes last, so a pixel ends with the value of the surface its ids show).
        let mut mirror_stencil = vec![0u32; self.mirrors.len()];
        for path in paths.iter().filter(|p| p.level == 1) {
            mirror_stencil[path.mirror.expect("level-1 paths have a mirror")] = path.stencil;
        }
        let layer0_copy_view = view(&t.layer0_copy);
        let layer0_group = (in_place && mirrors_in_sight).then(|| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("layer0 copy"),
                layout: &self.layer0_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&layer0_copy_view),
                }],
            })
        });
        for level in 0..levels {
            let layer = &t.layers[level];
            let level_paths: Vec<usize> = (0..paths.len()).filter(|&p| paths[p].level == level).collect();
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
                    layout: &self.mark_layout,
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
                pass.set_pipeline(&self.mark_pipeline);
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
            pass.set_pipeline(match (level, in_place, self.fault_skip_stencil_clip) {
                (0, _, _) => &self.direct_pipeline,
                (_, false, false) => &self.reflected_pipeline,
                (_, false, true) => &self.unclipped_pipeline,
                (_, true, false) => &self.in_place_pipeline,
                (_, true, true) => &self.unclipped_in_place_pipeline,
            });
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
