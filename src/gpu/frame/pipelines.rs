//! The raster frame's pipelines and bind-group layouts, built once per renderer; the composite
//! (one per frame depth, unrolled over its layers) built when a frame first needs it.

use super::plan::{DrawUniform, MAX_LAYERS};
use crate::gpu::context::GpuContext;
use crate::gpu::uniforms::{dynamic_entry, static_entry};
use crate::gpu::upload::GpuVertex;

/// The path block's WGSL declaration (`DrawUniform`), prepended to every shader that reads it.
pub const DRAW_WGSL: &str = include_str!("../draw.wgsl");

pub struct Pipelines {
    pub direct: wgpu::RenderPipeline,
    pub reflected: wgpu::RenderPipeline,
    /// The reflected pass without the stencil test: a deliberate fault for verification tests.
    pub unclipped: wgpu::RenderPipeline,
    /// The last layer of a one-bounce frame, composited in place into the colour (and its
    /// unclipped fault twin).
    pub in_place: wgpu::RenderPipeline,
    pub unclipped_in_place: wgpu::RenderPipeline,
    pub mark: wgpu::RenderPipeline,
    /// Occlusion frames: the nearest depth where a reflected level's stencil is 0.
    pub near_fill: wgpu::RenderPipeline,
    pub draw_layout: wgpu::BindGroupLayout,
    pub mark_layout: wgpu::BindGroupLayout,
    pub composite_bind_layout: wgpu::BindGroupLayout,
    pub layer0_layout: wgpu::BindGroupLayout,
    composite_layout: wgpu::PipelineLayout,
    /// Per frame depth, the composite for pixels the deepest mark left unmarked (stencil 0)
    /// and marked ones (built when first needed).
    composite: Vec<[Option<wgpu::RenderPipeline>; 2]>,
}

impl Pipelines {
    /// Every pipeline but the composites; validation errors surface in the caller's scope.
    pub fn new(ctx: &GpuContext) -> Pipelines {
        let device = &ctx.device;
        let clip_distances = ctx.report.clip_distances;
        // blend.wgsl is shared with the composite; an `enable` must come first.
        let (blend, scene_wgsl) = (include_str!("../blend.wgsl"), include_str!("../scene.wgsl"));
        let draw = DRAW_WGSL;
        let scene_source = if clip_distances {
            format!(
                "enable clip_distances;\n{blend}\n{draw}\n{scene_wgsl}\n{}",
                include_str!("../scene_clip_distances.wgsl")
            )
        } else {
            format!("{blend}\n{draw}\n{scene_wgsl}")
        };
        let scene_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(scene_source.into()),
        });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[dynamic_entry::<DrawUniform>(0, wgpu::ShaderStages::VERTEX_FRAGMENT)],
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
        let mut comp_entries = vec![static_entry(0, wgpu::ShaderStages::FRAGMENT)];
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
            // Each fragment entry has an `_exact` twin that writes its own depth (scene.wgsl).
            let fragment_entry =
                if ctx.report.exact_depth { format!("{fragment_entry}_exact") } else { fragment_entry.to_string() };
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
                    entry_point: Some(&fragment_entry),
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
        // A full-screen triangle of the scene shader: the stencil marks and the near-depth fill.
        let fullscreen =
            |label, layout, vs, fs, depth: wgpu::DepthStencilState, targets: &[Option<wgpu::ColorTargetState>]| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module: &scene_shader,
                        entry_point: Some(vs),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    primitive: Default::default(),
                    depth_stencil: Some(depth),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &scene_shader,
                        entry_point: Some(fs),
                        compilation_options: Default::default(),
                        targets,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        let mark_pipeline = fullscreen(
            "mark",
            &mark_pl,
            "vs_fullscreen",
            "fs_mark",
            depth_state(
                false,
                wgpu::CompareFunction::Always,
                wgpu::CompareFunction::Always,
                wgpu::StencilOperation::Replace,
            ),
            &[Some(wgpu::ColorTargetState::from(wgpu::TextureFormat::R32Uint))],
        );
        let masked = |format| wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::empty() };
        let near_fill = fullscreen(
            "near fill",
            &scene_layout,
            "vs_fullscreen_near",
            "fs_depth_only",
            depth_state(
                true,
                wgpu::CompareFunction::Always,
                wgpu::CompareFunction::Equal,
                wgpu::StencilOperation::Keep,
            ),
            &[Some(masked(wgpu::TextureFormat::Rg32Uint)), Some(masked(wgpu::TextureFormat::Rgba32Uint))],
        );
        Pipelines {
            near_fill,
            direct: direct_pipeline,
            reflected: reflected_pipeline,
            unclipped: unclipped_pipeline,
            in_place: in_place_pipeline,
            unclipped_in_place: unclipped_in_place_pipeline,
            mark: mark_pipeline,
            draw_layout,
            mark_layout,
            composite_bind_layout: composite_layout,
            layer0_layout,
            composite_layout: comp_pl,
            composite: vec![[None, None]; MAX_LAYERS],
        }
    }

    /// The scene pipeline of `level`: the direct one, or a reflected one (in place for a
    /// one-bounce frame; without the stencil clip when the fault is on).
    pub fn scene(&self, level: usize, in_place: bool, skip_stencil_clip: bool) -> &wgpu::RenderPipeline {
        match (level, in_place, skip_stencil_clip) {
            (0, _, _) => &self.direct,
            (_, false, false) => &self.reflected,
            (_, false, true) => &self.unclipped,
            (_, true, false) => &self.in_place,
            (_, true, true) => &self.unclipped_in_place,
        }
    }

    /// A composite built by [`Pipelines::composite`].
    pub fn built_composite(&self, depth: usize, marked: bool) -> &wgpu::RenderPipeline {
        self.composite[depth][marked as usize].as_ref().expect("built before the frame is encoded")
    }

    /// The composite over layers 0..=`depth`: composite.wgsl with one binding pair and one step
    /// per layer, for the pixels whose stencil is non-zero (`marked`) or zero.
    pub fn composite(
        &mut self,
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        depth: usize,
        marked: bool,
    ) -> &wgpu::RenderPipeline {
        if self.composite[depth][marked as usize].is_none() {
            let mut bindings = String::new();
            let mut layers = String::new();
            for k in 0..=depth {
                bindings += &format!("@group(0) @binding({}) var ids{k}: texture_2d<u32>;\n@group(0) @binding({}) var dif{k}: texture_2d<u32>;\n", 1 + k, 6 + k);
                let step = if k == 0 { "step_composited" } else { "step" };
                layers += &format!("    a = {step}(a, textureLoad(ids{k}, px, 0).x, textureLoad(dif{k}, px, 0));\n");
            }
            let source = format!(
                "{}\n{}",
                include_str!("../blend.wgsl"),
                include_str!("../composite.wgsl").replace("//@BINDINGS", &bindings).replace("//@LAYERS", &layers)
            );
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
                format: depth_format,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState { front: test, back: test, read_mask: 0xff, write_mask: 0 },
                bias: Default::default(),
            };
            self.composite[depth][marked as usize] =
                Some(device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("composite"),
                    layout: Some(&self.composite_layout),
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
        self.composite[depth][marked as usize].as_ref().unwrap()
    }
}
