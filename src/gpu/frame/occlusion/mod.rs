//! Two-phase hierarchical-Z occlusion culling of clusters on the GPU (`occlusion.wgsl`,
//! docs/METHOD.md §5 "Occlusion"): the engine-standard peer of a PVS, and a filter inside the
//! overlay. The CPU hands each level the clusters its paths keep after frustum (and PVS)
//! culling — work in proportion to those clusters — and the GPU does the rest: phase 1 draws
//! the ones visible last frame, a depth pyramid is built from what they left, phase 2 tests
//! every candidate against it and draws the newly visible. The history is kept per level and
//! per mirror seen last (paths sharing a slot share its bits, which only makes phase 1 draw
//! more); false culls are impossible by construction — box corners, the pyramid's farthest
//! depth, a pixel of guard band — and the suite checks it against frames without occlusion.

pub mod corners;
mod report;

pub use report::DrawnPolygons;

use bytemuck::{Pod, Zeroable};

use super::encode::grown;
use super::plan::{DrawUniform, MirrorPath, PathWork, MAX_LAYERS, MAX_MIRRORS};
use crate::error::{Error, Result};
use crate::gpu::chunks::Chunk;
use crate::gpu::context::GpuContext;
use crate::gpu::uniforms::{block_binding, block_offset, dynamic_entry};
use crate::gpu::upload::DrawIndex;

/// One compute step's parameters (`Step` in occlusion.wgsl), one dynamic-offset block each.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Step {
    width: u32,
    height: u32,
    level: u32,
    count: u32,
    phase: u32,
    candidates_at: u32,
    offsets_at: u32,
    segments_at: u32,
    segment_count: u32,
    history_read: u32,
    history_write: u32,
    history_words: u32,
    out_base: u32,
    records_at: u32,
    fault: u32,
    masks_at: u32,
    masks_read: u32,
    masks_write: u32,
    mask_words: u32,
    triangle_depth: u32,
    path_clip: [[f32; 4]; 4],
    path_scissor: [u32; 4],
    _pad: [u32; 24],
}
const _: () = assert!(crate::gpu::uniforms::is_aligned_block::<Step>());

/// A cluster as the shader reads it (`Cluster` in occlusion.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuCluster {
    lo: [f32; 3],
    first_index: u32,
    hi: [f32; 3],
    index_count: u32,
    /// The corners' quantisation (`corners::Quantization`; its `lo` is the box's).
    step: [f32; 3],
    polygons: u32,
    radius: [f32; 3],
    _pad: u32,
}

/// Words of one draw record: `DrawIndexedIndirectArgs`, then the polygons, clusters and
/// triangles of the clusters drawn, and the triangles tested one by one.
const RECORD_WORDS: u64 = 9;
const RECORD_BYTES: u64 = RECORD_WORDS * 4;
/// Words of a candidate's triangle mask (`MASK_WORDS` in occlusion.wgsl).
const MASK_WORDS: u32 = 4;
/// Triangles of a test cluster at most (a mask's bits): larger chunks are cut into runs.
pub const RUN_TRIANGLES: u32 = 32 * MASK_WORDS;
/// History slots: one per level and mirror seen last (or none, the direct view).
const SLOTS: usize = MAX_LAYERS * (MAX_MIRRORS + 1);
/// History slots the buffer holds at first; it grows (and forgets) when a frame needs more.
const FIRST_SLOT_CAPACITY: u32 = 4;
/// Clusters the candidate word addresses (the top 8 bits name the path's segment).
pub const MAX_CLUSTERS: usize = 1 << 24;

/// The slot of `path`'s history.
fn slot(path: &MirrorPath) -> u32 {
    (path.level * (MAX_MIRRORS + 1) + path.mirror.map_or(0, |m| m + 1)) as u32
}

/// Pyramid levels of a `size` frame: halved (rounding up) down to one texel.
fn pyramid_levels(size: (u32, u32)) -> u32 {
    let mut levels = 1;
    let (mut w, mut h) = size;
    while w > 1 || h > 1 {
        w = w.div_ceil(2);
        h = h.div_ceil(2);
        levels += 1;
    }
    levels
}

/// Texels of every pyramid level together.
fn pyramid_texels(size: (u32, u32)) -> u64 {
    (0..pyramid_levels(size)).map(|k| (size.0.div_ceil(1 << k) as u64) * (size.1.div_ceil(1 << k) as u64)).sum()
}

/// One level's candidates as the shader reads them.
#[derive(Clone, Debug, Default)]
struct LevelWork {
    /// Cluster | segment << 24, in path order then cluster order.
    candidates: Vec<u32>,
    /// Per segment (one per path with candidates): start, end, path, history slot.
    segments: Vec<[u32; 4]>,
    /// Per segment, its path's last mirror (`None`: the direct view).
    segment_mirrors: Vec<Option<usize>>,
    /// Indices the candidates hold (the most either phase can draw).
    indices: u64,
    /// u32 offsets into the work buffer.
    candidates_at: u32,
    offsets_at: [u32; 2],
    segments_at: u32,
    /// Per phase, the triangles each candidate draws (`MASK_WORDS` words a candidate).
    masks_at: [u32; 2],
    /// The level's first draw record in phase 1; phase 2's follow its segments.
    records_at: u32,
}

/// What the last occlusion frame handed the GPU, kept to read its figures back.
#[derive(Clone, Debug, Default)]
pub struct OcclusionFrame {
    levels: Vec<LevelWork>,
    records: u32,
    /// The pyramid's levels (0 where no level had candidates: nothing was built).
    pub pyramid_levels: u32,
    /// Step blocks before the levels' (one per pyramid level of the frame's size).
    pyramid_steps: u32,
}

/// A level's figures, read back after the frame: what both phases drew.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct OcclusionCounts {
    pub candidates: u64,
    pub clusters_drawn: u64,
    /// Triangles submitted: those of the clusters drawn that may cover a pixel centre.
    pub triangles: u64,
    /// Triangles of the clusters drawn (the rest cover no pixel centre, so they are left out:
    /// no fragment is lost).
    pub triangles_of_clusters: u64,
    /// Triangles phase 2 tested one by one: those of the candidates whose box passed (the
    /// selection's main work).
    pub triangles_tested: u64,
    pub polygons: u64,
}

pub(super) struct Occlusion {
    layout: wgpu::BindGroupLayout,
    pyramid_base: wgpu::ComputePipeline,
    pyramid_down: wgpu::ComputePipeline,
    classify: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    copy: wgpu::ComputePipeline,
    clusters: wgpu::Buffer,
    /// The test's clusters: each chunk's triangles in runs of at most [`RUN_TRIANGLES`] (first
    /// index, index count), and per chunk its first run (one more entry: the end).
    pub(super) runs: Vec<(u32, u32)>,
    chunk_runs: Vec<u32>,
    /// Per slot in use, its cluster bits (`history_words` words: shown last frame or not) and
    /// its triangle masks (`mask_words`: which were shown), each twice — last frame's and this
    /// frame's: `[bits; 2 × capacity][masks; 2 × capacity]`.
    history: wgpu::Buffer,
    history_words: u32,
    mask_words: u32,
    /// Per history slot ([`slot`]), its place in the buffer, given on first use.
    slot_places: Vec<Option<u32>>,
    /// Which half this frame writes.
    parity: bool,
    steps: Option<wgpu::Buffer>,
    work: Option<wgpu::Buffer>,
    records: Option<wgpu::Buffer>,
    records_read: Option<wgpu::Buffer>,
    pyramid: Option<wgpu::Buffer>,
    out_indices: Option<wgpu::Buffer>,
    max_binding: u64,
    pub(super) frame: OcclusionFrame,
}

/// Storage buffers the occlusion test binds.
pub const STORAGE_BUFFERS: u32 = 8;

/// Whether `ctx`'s adapter can run the occlusion test: compute shaders and
/// [`STORAGE_BUFFERS`] storage buffers per stage.
pub fn supported(ctx: &GpuContext) -> bool {
    ctx.report.compute && ctx.device.limits().max_storage_buffers_per_shader_stage >= STORAGE_BUFFERS
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// `current` grown to hold `bytes` where it is missing or too small ([`grown`]: the frame's one
/// rule for per-frame buffers, which grow and are never shrunk).
fn ensure(
    device: &wgpu::Device,
    current: &mut Option<wgpu::Buffer>,
    bytes: u64,
    usage: wgpu::BufferUsages,
    label: &str,
) {
    if let Some(buffer) = grown(device, current.as_ref(), bytes, 1 << 12, usage, label) {
        *current = Some(buffer);
    }
}

impl Occlusion {
    /// The pipelines and the static cluster table of the scene's `draws`; an error where the
    /// adapter cannot run them.
    pub fn new(ctx: &GpuContext, draws: &DrawIndex) -> Result<Occlusion> {
        let chunks = &draws.chunks;
        if !supported(ctx) {
            return Err(Error::Gpu(format!(
                "'{}' ({}) cannot run the occlusion test: it needs compute shaders and {STORAGE_BUFFERS} storage buffers per stage",
                ctx.report.name, ctx.report.backend
            )));
        }
        let (runs, chunk_runs) = test_runs(chunks);
        if runs.len() > MAX_CLUSTERS {
            return Err(Error::Gpu(format!(
                "{} clusters (of at most {RUN_TRIANGLES} triangles): the occlusion test addresses at most {MAX_CLUSTERS}",
                runs.len(),
            )));
        }
        let device = &ctx.device;
        let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("occlusion.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                format!("{}\n{}", super::pipelines::DRAW_WGSL, include_str!("../../occlusion.wgsl")).into(),
            ),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("occlusion"),
            entries: &[
                dynamic_entry::<Step>(0, wgpu::ShaderStages::COMPUTE),
                storage_entry(1, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Texture {
                        // Not `Depth`: GLSL has no `textureLoad` of a depth texture, and a depth
                        // aspect binds as unfilterable float too.
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_entry(3, true),
                storage_entry(4, true),
                storage_entry(5, false),
                storage_entry(6, false),
                storage_entry(7, false),
                storage_entry(8, true),
                storage_entry(9, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 10,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("occlusion"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pipeline_layout),
                module: &shader,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        // A run keeps its chunk's box: the corners are quantised in it. It counts the polygons
        // whose triangles start in it (so run sums count each polygon once).
        let polygon_starts = draws.polygon_starts();
        let mut table: Vec<GpuCluster> = Vec::with_capacity(runs.len());
        for (c, k) in chunks.iter().zip(chunk_runs.windows(2)) {
            let q = corners::Quantization::of(c);
            for &(first_index, index_count) in &runs[k[0] as usize..k[1] as usize] {
                table.push(GpuCluster {
                    lo: c.bounds.min.to_array(),
                    first_index,
                    hi: c.bounds.max.to_array(),
                    index_count,
                    step: q.step.to_array(),
                    polygons: polygon_starts.starting_in(first_index..first_index + index_count),
                    radius: q.radius.to_array(),
                    _pad: 0,
                });
            }
        }
        if table.is_empty() {
            table.push(GpuCluster::zeroed());
        }
        let clusters = wgpu::util::DeviceExt::create_buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("occlusion clusters"),
                contents: bytemuck::cast_slice(&table),
                usage: wgpu::BufferUsages::STORAGE,
            },
        );
        let history_words = (runs.len().div_ceil(32)).max(1) as u32;
        let mask_words = (runs.len().max(1) as u32) * MASK_WORDS;
        let history = history_buffer(device, FIRST_SLOT_CAPACITY, history_words + mask_words);
        let (pyramid_base, pyramid_down) = (pipeline("pyramid_base"), pipeline("pyramid_down"));
        let (classify, scan, copy) = (pipeline("classify"), pipeline("scan"), pipeline("copy"));
        let errors = (pollster::block_on(scope.pop()), pollster::block_on(internal.pop()));
        if let Some(e) = errors.0.or(errors.1) {
            return Err(Error::Gpu(format!(
                "creating the occlusion test's pipelines on '{}' ({}): {e}",
                ctx.report.name, ctx.report.backend
            )));
        }
        Ok(Occlusion {
            pyramid_base,
            pyramid_down,
            classify,
            scan,
            copy,
            layout,
            clusters,
            runs,
            chunk_runs,
            history,
            history_words,
            mask_words,
            slot_places: vec![None; SLOTS],
            parity: false,
            steps: None,
            work: None,
            records: None,
            records_read: None,
            pyramid: None,
            out_indices: None,
            max_binding: device.limits().max_storage_buffer_binding_size,
            frame: OcclusionFrame::default(),
        })
    }

    /// The place in the history buffer of history slot `slot`, given on its first use; where the
    /// buffer is full it is made twice as large, and what earlier frames saw is forgotten (a
    /// handful of slots serve a scene: one per level and mirror seen last).
    fn place(&mut self, ctx: &GpuContext, slot: u32) -> Result<u32> {
        if let Some(place) = self.slot_places[slot as usize] {
            return Ok(place);
        }
        let place = self.slot_places.iter().flatten().count() as u32;
        if place >= self.slot_capacity() {
            let capacity = 2 * self.slot_capacity();
            let bytes = 2 * capacity as u64 * self.slot_words() as u64 * 4;
            if bytes > self.max_binding {
                return Err(Error::Gpu(format!(
                    "the occlusion test's history of {capacity} slots needs {bytes} bytes; the adapter binds at most {}",
                    self.max_binding
                )));
            }
            self.history = history_buffer(&ctx.device, capacity, self.slot_words());
        }
        self.slot_places[slot as usize] = Some(place);
        Ok(place)
    }

    /// History slots the buffer holds ([`history_buffer`]'s size).
    fn slot_capacity(&self) -> u32 {
        (self.history.size() / (2 * 4 * self.slot_words() as u64)) as u32
    }

    /// Words of one history slot: its cluster bits and its triangle masks.
    fn slot_words(&self) -> u32 {
        self.history_words + self.mask_words
    }

    /// Forgets what earlier frames saw: the next frame's phase 1 draws nothing.
    pub fn clear_history(&mut self, queue: &wgpu::Queue) {
        let zeros = vec![0u8; self.history.size() as usize];
        queue.write_buffer(&self.history, 0, &zeros);
    }

    /// Lays out this frame's candidates (the `occluded` clusters of each path's work) level by
    /// level, uploads them with the steps' parameters and returns the bytes uploaded. Nothing
    /// is uploaded for a frame without candidates.
    pub fn prepare(
        &mut self,
        ctx: &GpuContext,
        paths: &[MirrorPath],
        works: &[&PathWork],
        draws: &[DrawUniform],
        levels: usize,
        size: (u32, u32),
        triangle_depth: bool,
        fault: bool,
    ) -> Result<u64> {
        let mut frame = OcclusionFrame::default();
        let mut at = 0u32;
        for level in 0..levels {
            let mut lw = LevelWork::default();
            for (p, (path, work)) in paths.iter().zip(works).enumerate() {
                if path.level != level || work.occluded.is_empty() {
                    continue;
                }
                let segment = lw.segments.len() as u32;
                let start = lw.candidates.len() as u32;
                let runs = &self.chunk_runs;
                lw.candidates.extend(
                    (work.occluded.iter())
                        .flat_map(|&c| runs[c as usize]..runs[c as usize + 1])
                        .map(|r| r | (segment << 24)),
                );
                lw.segments.push([start, lw.candidates.len() as u32, p as u32, self.place(ctx, slot(path))?]);
                lw.segment_mirrors.push(path.mirror);
                lw.indices += work.occluded_indices;
            }
            // Candidates and segments are uploaded; the offsets are the GPU's own.
            let n = lw.candidates.len() as u32;
            lw.candidates_at = at;
            lw.segments_at = at + n;
            lw.offsets_at = [at + n + 4 * lw.segments.len() as u32, at + n + 4 * lw.segments.len() as u32 + n + 1];
            lw.masks_at = [lw.offsets_at[1] + n + 1, lw.offsets_at[1] + n + 1 + MASK_WORDS * n];
            at = lw.masks_at[1] + MASK_WORDS * n;
            lw.records_at = frame.records;
            frame.records += 2 * lw.segments.len() as u32;
            frame.levels.push(lw);
        }
        let any = frame.levels.iter().any(|l| !l.candidates.is_empty());
        frame.pyramid_steps = pyramid_levels(size);
        frame.pyramid_levels = if any { frame.pyramid_steps } else { 0 };
        let region = frame.levels.iter().map(|l| l.indices).max().unwrap_or(0);
        let out_bytes = 2 * region * 4;
        if out_bytes > self.max_binding {
            return Err(Error::Gpu(format!(
                "the occlusion test's index lists need {out_bytes} bytes; the adapter binds at most {}",
                self.max_binding
            )));
        }
        let device = &ctx.device;
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        ensure(device, &mut self.work, at.max(1) as u64 * 4, storage, "occlusion work");
        ensure(
            device,
            &mut self.records,
            frame.records.max(1) as u64 * RECORD_BYTES,
            storage | wgpu::BufferUsages::INDIRECT,
            "occlusion draws",
        );
        ensure(
            device,
            &mut self.records_read,
            frame.records.max(1) as u64 * RECORD_BYTES,
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            "occlusion draws read",
        );
        ensure(
            device,
            &mut self.pyramid,
            pyramid_texels(size) * 4,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            "depth pyramid",
        );
        ensure(
            device,
            &mut self.out_indices,
            out_bytes.max(4),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDEX,
            "occluded indices",
        );
        // Steps: the pyramid's levels, then two per frame level.
        let (bits, masks) = (self.slot_capacity() * self.history_words, self.slot_capacity() * self.mask_words);
        let (read, write) = if self.parity { (1, 0) } else { (0, 1) };
        let base = Step {
            width: size.0,
            height: size.1,
            history_read: read * bits,
            history_write: write * bits,
            history_words: self.history_words,
            masks_read: 2 * bits + read * masks,
            masks_write: 2 * bits + write * masks,
            mask_words: self.mask_words,
            triangle_depth: triangle_depth as u32,
            fault: fault as u32,
            ..Zeroable::zeroed()
        };
        let mut steps: Vec<Step> = (0..pyramid_levels(size)).map(|k| Step { level: k, ..base }).collect();
        for lw in &frame.levels {
            // A level of one path: its transform and scissor in the step (`path_view`).
            let single = (lw.segments.len() == 1).then(|| &draws[lw.segments[0][2] as usize]);
            for phase in 1..=2u32 {
                steps.push(Step {
                    count: lw.candidates.len() as u32,
                    phase,
                    candidates_at: lw.candidates_at,
                    offsets_at: lw.offsets_at[phase as usize - 1],
                    segments_at: lw.segments_at,
                    segment_count: lw.segments.len() as u32,
                    out_base: if phase == 1 { 0 } else { region as u32 },
                    records_at: lw.records_at + (phase - 1) * lw.segments.len() as u32,
                    masks_at: lw.masks_at[phase as usize - 1],
                    path_clip: single.map_or([[0.0; 4]; 4], |d| d.clip_from_world),
                    path_scissor: single.map_or([0; 4], |d| d.scissor),
                    ..base
                });
            }
        }
        ensure(
            device,
            &mut self.steps,
            std::mem::size_of_val(&steps[..]) as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            "occlusion steps",
        );
        let queue = &ctx.queue;
        queue.write_buffer(self.steps.as_ref().expect("ensured"), 0, bytemuck::cast_slice(&steps));
        let mut uploaded = std::mem::size_of_val(&steps[..]) as u64;
        let work = self.work.as_ref().expect("ensured");
        for lw in frame.levels.iter().filter(|l| !l.candidates.is_empty()) {
            queue.write_buffer(work, lw.candidates_at as u64 * 4, bytemuck::cast_slice(&lw.candidates));
            queue.write_buffer(work, lw.segments_at as u64 * 4, bytemuck::cast_slice(&lw.segments));
            uploaded += (lw.candidates.len() * 4 + lw.segments.len() * 16) as u64;
        }
        self.frame = frame;
        Ok(uploaded)
    }

    /// Whether the frame prepared last has candidates at `level`.
    pub fn has_level(&self, level: usize) -> bool {
        self.frame.levels.get(level).is_some_and(|l| !l.candidates.is_empty())
    }

    /// The bind group of this frame's buffers, the depth target's depth aspect and the frame's
    /// path blocks (made per frame: a few handles, and never stale after a buffer grows).
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        depth: &wgpu::TextureView,
        draws: &wgpu::Buffer,
        indices: &wgpu::Buffer,
        corners: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        fn whole(b: &Option<wgpu::Buffer>) -> wgpu::BindingResource<'_> {
            b.as_ref().expect("prepared").as_entire_binding()
        }
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("occlusion"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: block_binding::<Step>(self.steps.as_ref().expect("prepared")),
                },
                wgpu::BindGroupEntry { binding: 1, resource: whole(&self.pyramid) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(depth) },
                wgpu::BindGroupEntry { binding: 3, resource: self.clusters.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: draws.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: whole(&self.work) },
                wgpu::BindGroupEntry { binding: 6, resource: self.history.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 7, resource: whole(&self.records) },
                wgpu::BindGroupEntry { binding: 8, resource: indices.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 9, resource: whole(&self.out_indices) },
                wgpu::BindGroupEntry { binding: 10, resource: wgpu::BindingResource::TextureView(corners) },
            ],
        })
    }

    /// Clears this frame's draw records and the cluster bits it writes (the masks are read only
    /// where a bit is set, so they need no clearing).
    pub fn begin(&self, enc: &mut wgpu::CommandEncoder) {
        let half = self.slot_capacity() as u64 * self.history_words as u64 * 4;
        enc.clear_buffer(&self.history, if self.parity { 0 } else { half }, Some(half));
        if self.frame.records > 0 {
            enc.clear_buffer(
                self.records.as_ref().expect("prepared"),
                0,
                Some(self.frame.records as u64 * RECORD_BYTES),
            );
        }
    }

    fn step_offset(&self, level: usize, phase: u32) -> u32 {
        block_offset::<Step>(self.frame.pyramid_steps as usize + 2 * level + phase as usize - 1)
    }

    /// Phase `phase` of `level`: classifies its candidates, sums the kept indices and copies
    /// them into each path's list.
    pub fn encode_select(
        &self,
        enc: &mut wgpu::CommandEncoder,
        group: &wgpu::BindGroup,
        level: usize,
        phase: u32,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        let n = self.frame.levels[level].candidates.len() as u32;
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("occlusion select"),
            timestamp_writes: timestamps,
        });
        pass.set_bind_group(0, group, &[self.step_offset(level, phase)]);
        let (x, y) = grid(n.div_ceil(64));
        pass.set_pipeline(&self.classify);
        pass.dispatch_workgroups(x, y, 1);
        pass.set_pipeline(&self.scan);
        pass.dispatch_workgroups(1, 1, 1);
        let (x, y) = grid(n.div_ceil(64));
        pass.set_pipeline(&self.copy);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// The depth pyramid of what the depth target holds now.
    pub fn encode_pyramid(
        &self,
        enc: &mut wgpu::CommandEncoder,
        group: &wgpu::BindGroup,
        size: (u32, u32),
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("depth pyramid"),
            timestamp_writes: timestamps,
        });
        for k in 0..pyramid_levels(size) {
            pass.set_bind_group(0, group, &[block_offset::<Step>(k as usize)]);
            let (w, h) = (size.0.div_ceil(1 << k), size.1.div_ceil(1 << k));
            pass.set_pipeline(if k == 0 { &self.pyramid_base } else { &self.pyramid_down });
            pass.dispatch_workgroups(w.div_ceil(8), h.div_ceil(8), 1);
        }
    }

    /// The segments of `level`: (segment, path).
    pub fn segments(&self, level: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.frame
            .levels
            .get(level)
            .into_iter()
            .flat_map(|l| l.segments.iter().enumerate().map(|(g, s)| (g, s[2] as usize)))
    }

    /// Draws phase `phase`'s list of `segment` at `level` (the path's uniforms already bound).
    pub fn draw(&self, pass: &mut wgpu::RenderPass, level: usize, phase: u32, segment: usize) {
        let lw = &self.frame.levels[level];
        let record = lw.records_at as u64 + (phase as u64 - 1) * lw.segments.len() as u64 + segment as u64;
        pass.set_index_buffer(self.out_indices.as_ref().expect("prepared").slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed_indirect(self.records.as_ref().expect("prepared"), record * RECORD_BYTES);
    }

    /// Records the copy of the frame's draw records for [`Occlusion::read_counts`], and makes
    /// this frame's history the next frame's.
    pub fn end(&mut self, enc: &mut wgpu::CommandEncoder) {
        if self.frame.records > 0 {
            let bytes = self.frame.records as u64 * RECORD_BYTES;
            enc.copy_buffer_to_buffer(
                self.records.as_ref().expect("prepared"),
                0,
                self.records_read.as_ref().expect("prepared"),
                0,
                bytes,
            );
        }
        self.parity = !self.parity;
    }
}

/// The occlusion test's clusters: each chunk's index range cut into runs of at most
/// [`RUN_TRIANGLES`] (a triangle mask's bits; the shading mesh's subdivision and T-junction
/// filler make some chunks larger), and per chunk the index of its first run, with the end last.
fn test_runs(chunks: &[Chunk]) -> (Vec<(u32, u32)>, Vec<u32>) {
    let most = 3 * RUN_TRIANGLES;
    let mut runs = Vec::with_capacity(chunks.len());
    let mut chunk_runs = Vec::with_capacity(chunks.len() + 1);
    for c in chunks {
        chunk_runs.push(runs.len() as u32);
        let end = c.first_index + c.index_count;
        runs.extend((c.first_index..end).step_by(most as usize).map(|first| (first, most.min(end - first))));
    }
    chunk_runs.push(runs.len() as u32);
    (runs, chunk_runs)
}

/// The history of `capacity` slots of `words` words each, twice (last frame's and this frame's),
/// zeroed: nothing seen.
fn history_buffer(device: &wgpu::Device, capacity: u32, words: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("occlusion history"),
        size: 2 * capacity as u64 * words as u64 * 4,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Workgroups as a grid of at most 65,535 columns (the per-dimension limit).
fn grid(groups: u32) -> (u32, u32) {
    const MAX: u32 = 65_535;
    if groups <= MAX {
        (groups.max(1), 1)
    } else {
        (MAX, groups.div_ceil(MAX))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;

    /// Every chunk's triangles, in order, in runs of at most a mask's bits, each run whole
    /// triangles of one chunk.
    #[test]
    fn runs_cut_chunks_at_a_mask_of_triangles() {
        let chunk = |first_index: u32, triangles: u32| Chunk {
            first_index,
            index_count: 3 * triangles,
            bounds: Aabb::new(glam::Vec3::ZERO, glam::Vec3::ONE),
            polygons: 1,
            mirror: None,
        };
        let most = RUN_TRIANGLES;
        let chunks = [chunk(0, 5), chunk(15, 2 * most + 44), chunk(15 + 3 * (2 * most + 44), most)];
        let (runs, chunk_runs) = test_runs(&chunks);
        let triangles: Vec<u32> = runs.iter().map(|r| r.1 / 3).collect();
        assert_eq!(triangles, [5, most, most, 44, most]);
        assert_eq!(chunk_runs, [0, 1, 4, 5]);
        for w in runs.windows(2) {
            assert_eq!(w[0].0 + w[0].1, w[1].0, "runs follow one another: {runs:?}");
        }
    }
}
