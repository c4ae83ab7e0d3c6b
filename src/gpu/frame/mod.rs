//! Raster frames (docs/METHOD.md §5, docs/CONVENTIONS.md): the direct view, then for each mirror
//! path (a chain of mirrors seen in one another) the scene drawn through the path's reflection
//! transform, stencil-limited to the pixels where the parent layer shows that mirror and
//! clipped beyond the mirror's plane; then the composite `L = (1 − k_r)·D + k_r·L_reflected`.
//!
//! `plan` decides what a frame draws (pure, unit-tested); `pipelines` holds the wgpu pipelines;
//! `encode` records the passes. Clipping beyond the mirror plane uses the tracer's
//! `mirror_clip_epsilon` against the plane, not an oblique near plane, because that keeps the
//! reversed-Z depth precision: by clip distances where the adapter has them (the fragment
//! shader then has no `discard` and the stencil test stays early), else by `discard`.

mod encode;
pub mod occlusion;
mod pipelines;
pub mod plan;

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use self::encode::Targets;
use self::pipelines::Pipelines;
use self::plan::FrameMirror;
pub use self::plan::MAX_LAYERS;

/// Refuses a bounce count the raster core cannot draw, before a GPU is opened.
pub fn check_depth(depth: u32) -> crate::Result<()> {
    if depth as usize >= MAX_LAYERS {
        return Err(crate::Error::Param {
            field: "depth",
            message: format!("{depth}: the raster core draws at most {} bounces", MAX_LAYERS - 1),
        });
    }
    Ok(())
}
use super::context::GpuContext;
use super::readback::read_texture_layer;
use super::upload::GpuScene;
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::ids::{MirrorId, PolygonId};
use crate::tracer::Frame;
use crate::world::World;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RasterMode {
    /// Everything, every mirror path.
    Brute,
    /// The same, with per-chunk frustum culling of direct and reflected draws and mirrors
    /// outside the (virtual) frustum skipped.
    Frustum,
    /// Frustum culling, then two-phase hierarchical-Z occlusion culling of the clusters left,
    /// on every pass (`occlusion`: the engine-standard peer of a PVS).
    Occlusion,
}

/// What a frame drew: the whole scene, frustum-culled, or the walkthrough's sets (overlay).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameMode {
    /// Everything, every mirror path (the reference method).
    #[default]
    Brute,
    /// Per-chunk frustum culling of direct and reflected draws.
    Frustum,
    /// Only the baked PVS and the reflected PVS through the mirrors with incident beams, per
    /// cluster culled against each pass's (virtual) frustum and mirror rectangle.
    Overlay,
    /// Exactly the polygons the tracer sees in this frame, per layer: the lower bound of any
    /// culling method (the "OPT" renderer of the occlusion-culling literature).
    Ideal,
    /// Frustum culling and two-phase hierarchical-Z occlusion culling of clusters, no PVS.
    Occlusion,
    /// The overlay's sets (PVS ∩ frustum), then occlusion-culled on every pass.
    #[serde(rename = "overlay-occlusion")]
    OverlayOcclusion,
}

impl FrameMode {
    /// Whether the mode draws a PVS database's sets.
    pub fn needs_pvs(self) -> bool {
        matches!(self, FrameMode::Overlay | FrameMode::OverlayOcclusion)
    }

    /// Whether the mode culls by occlusion, whose phase 1 draws what the frame before found
    /// visible: a frame of a camera at rest needs two frames before it to be steady.
    pub fn occludes(self) -> bool {
        matches!(self, FrameMode::Occlusion | FrameMode::OverlayOcclusion)
    }
}

crate::util::named_enum!(FrameMode {
    Brute => "brute",
    Frustum => "frustum",
    Overlay => "overlay",
    Ideal => "ideal",
    Occlusion => "occlusion",
    OverlayOcclusion => "overlay-occlusion",
});

/// What a [`VisibleSet`]'s ids count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SetUnit {
    /// Clusters of the scene's [`crate::scene::ClusterTable`] (the walkthrough's PVS): each
    /// path culls them by their boxes and draws what is left as index ranges.
    #[default]
    Clusters,
    /// Single polygons (the `ideal` frame: exactly what the tracer sees), drawn as they are.
    Polygons,
}

/// Sets chosen by the caller (the walkthrough's PVS, or the ideal frame's), drawn instead of the
/// whole scene in the direct view and through the first bounce; deeper bounces are
/// frustum-culled.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VisibleSet {
    pub unit: SetUnit,
    /// Ids drawn in the direct view (ascending).
    pub direct: Vec<u32>,
    /// Per mirror to reflect in: the ids drawn through it (ascending). A mirror not listed
    /// gets no reflection pass at all.
    pub reflected: Vec<(MirrorId, Vec<u32>)>,
}

impl VisibleSet {
    /// A polygon-granular set.
    pub fn of_polygons(direct: Vec<PolygonId>, reflected: Vec<(MirrorId, Vec<PolygonId>)>) -> VisibleSet {
        let ids = |v: Vec<PolygonId>| v.into_iter().map(|id| id.0).collect();
        VisibleSet {
            unit: SetUnit::Polygons,
            direct: ids(direct),
            reflected: reflected.into_iter().map(|(m, v)| (m, ids(v))).collect(),
        }
    }

    /// The ids drawn in the direct view (`None`) or through `mirror`'s first bounce, if the
    /// set has them.
    pub fn ids(&self, mirror: Option<usize>) -> Option<&[u32]> {
        match mirror {
            None => Some(&self.direct),
            Some(m) => self.reflected.iter().find(|(rm, _)| rm.index() == m).map(|(_, v)| v.as_slice()),
        }
    }

    /// Whether polygon `id` is in the set drawn in the direct view (`None`) or through
    /// `mirror`; a cluster set holds a polygon when it holds the polygon's cluster (before
    /// culling, which removes only what a frustum cannot show).
    pub fn holds(&self, mirror: Option<usize>, id: PolygonId, clusters: &crate::scene::ClusterTable) -> bool {
        let Some(ids) = self.ids(mirror) else { return false };
        let key = match self.unit {
            SetUnit::Clusters => clusters.cluster_of(id),
            SetUnit::Polygons => id.0,
        };
        ids.binary_search(&key).is_ok()
    }

    /// The polygons of the set, as a polygon-granular set (expanded through `clusters`).
    pub fn to_polygons(&self, clusters: &crate::scene::ClusterTable) -> VisibleSet {
        match self.unit {
            SetUnit::Polygons => self.clone(),
            SetUnit::Clusters => {
                let ids = |v: &[u32]| clusters.polygons_of(v.iter().copied()).into_iter().map(|p| p.0).collect();
                VisibleSet {
                    unit: SetUnit::Polygons,
                    direct: ids(&self.direct),
                    reflected: self.reflected.iter().map(|(m, v)| (*m, ids(v))).collect(),
                }
            }
        }
    }
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RasterStats {
    pub mode: FrameMode,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub mirror_paths: usize,
    pub triangles_direct: u64,
    pub triangles_reflected: u64,
    /// Polygons submitted in the direct view and through mirrors (each path counts its own).
    pub polygons_direct: u64,
    pub polygons_reflected: u64,
    /// Draw commands recorded (an indirect multi-draw counts once) and the index ranges they
    /// draw.
    pub draw_calls: u64,
    pub index_ranges: u64,
    /// CPU time from the camera to the recorded commands: culling, draw lists, encoding (a GL
    /// queue replays them at submission, which on a CPU driver is the drawing itself).
    pub cpu_seconds: f64,
    /// The part of `cpu_seconds` spent planning the paths' draws: each path's clusters culled
    /// against its planes (a set's, or the scene's), the occlusion candidates gathered, and the
    /// indirect arguments written.
    pub plan_seconds: f64,
    /// Bytes written to the GPU for this frame: indirect arguments and uniform blocks.
    pub upload_bytes: u64,
    /// Submission to completion, without the readback.
    pub wall_seconds: f64,
    /// From timestamp queries, where the adapter has them.
    pub gpu_seconds: Option<f64>,
    pub readback_seconds: f64,
    /// Occlusion culling's figures, where the frame used it.
    pub occlusion: Option<OcclusionStats>,
    /// Per mirror path (path 0: the direct view), what it drew.
    pub paths: Vec<PathFigures>,
}

/// What one mirror path of a frame drew.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PathFigures {
    pub level: usize,
    /// The path's mirrors, first bounce first (none: the direct view).
    pub mirrors: Vec<usize>,
    pub polygons: u64,
    pub triangles: u64,
}

/// What occlusion culling did in a frame: per level, the clusters tested and what both phases
/// drew, and where phase 1's history came from.
#[derive(Clone, Debug, Default, Serialize)]
pub struct OcclusionStats {
    /// `previous frame` (this renderer's last occlusion frame, whatever its camera) or `empty`
    /// (the first frame, or after a reset: phase 1 draws nothing and nothing is culled).
    pub history: &'static str,
    /// Depth pyramid levels built per level (0: no candidates, nothing built).
    pub pyramid_levels: u32,
    /// GPU time of the occlusion test's compute passes, within the frame's `gpu_seconds`, where
    /// the adapter has timestamps: the depth pyramids, and both phases' selection (test,
    /// prefix sum, copy).
    pub pyramid_seconds: Option<f64>,
    pub select_seconds: Option<f64>,
    /// Per level, whether the test was skipped because it could not pay (too few triangles
    /// for the pixels: `plan::OCCLUSION_MIN_TRIANGLES_PER_PIXEL`); a skipped level is drawn as
    /// without occlusion culling.
    pub skipped: Vec<bool>,
    pub levels: Vec<occlusion::OcclusionCounts>,
}

/// Timestamps a frame writes: its start and end, then a pair per occlusion compute pass (three
/// per level: phase 1's selection, the pyramid, phase 2's selection).
const TIMESTAMPS: u32 = 2 + 6 * MAX_LAYERS as u32;

pub struct Renderer {
    pub ctx: GpuContext,
    pub scene: GpuScene,
    pipelines: Pipelines,
    /// Test-only fault: draw reflections without the stencil clip (verification must flag it).
    pub fault_skip_stencil_clip: bool,
    /// The occlusion test runs at a level only where its candidates hold at least this many
    /// triangles per pixel of the level's scissors (0: always).
    pub occlusion_min_triangles_per_pixel: f64,
    /// Test-only fault: the occlusion test fails every cluster (verification must flag it).
    pub fault_occlusion_culls_all: bool,
    /// Whether phase 2 tests each triangle's depth against the pyramid at the pixel centres it
    /// may cover, beside whether it covers one (on by default; off, a frame draws more triangles
    /// and selects them for about the same time on lavapipe: docs/METHOD.md §5, "Occlusion").
    pub occlusion_triangle_depth: bool,
    targets: Option<Targets>,
    mirrors: Vec<FrameMirror>,
    background: Vec3,
    /// The composite pass's uniform block (the background).
    composite_uniform: wgpu::Buffer,
    clip_epsilon: f32,
    timestamps: Option<(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
    /// The frame's indirect draw arguments (grown as needed, never shrunk).
    indirect_args: Option<wgpu::Buffer>,
    /// The frame's uniform blocks, one per path, and their bind group (grown as needed).
    draw_blocks: Option<(wgpu::Buffer, wgpu::BindGroup)>,
    /// ID layers the last frame drew (levels without mirror paths are skipped).
    drawn_levels: usize,
    /// The occlusion test's pipelines and history (made by the first frame that uses it).
    occlusion: Option<occlusion::Occlusion>,
    /// Whether the occlusion history holds a frame.
    occlusion_warm: bool,
}

impl Renderer {
    pub fn new(ctx: GpuContext, world: &World) -> Result<Renderer> {
        let scene = &world.scene;
        if scene.mirrors.len() > plan::MAX_MIRRORS {
            return Err(Error::Gpu(format!(
                "scene '{}' has {} mirrors; the raster core supports {}",
                scene.name,
                scene.mirrors.len(),
                plan::MAX_MIRRORS
            )));
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let gpu_scene = GpuScene::upload(device, &ctx.queue, world, occlusion::supported(&ctx));
        let pipelines = Pipelines::new(&ctx);
        let timestamps = ctx.report.timestamps.then(|| {
            let qs = device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("frame time"),
                ty: wgpu::QueryType::Timestamp,
                count: TIMESTAMPS,
            });
            let resolve = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ts resolve"),
                size: 8 * TIMESTAMPS as u64,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let read = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ts read"),
                size: 8 * TIMESTAMPS as u64,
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
            pipelines,
            fault_skip_stencil_clip: false,
            fault_occlusion_culls_all: false,
            occlusion_triangle_depth: true,
            occlusion_min_triangles_per_pixel: plan::OCCLUSION_MIN_TRIANGLES_PER_PIXEL,
            targets: None,
            mirrors: FrameMirror::of_scene(scene),
            background: scene.shading.background,
            composite_uniform: encode::composite_uniform(&ctx.device, scene.shading.background),
            clip_epsilon: scene.mirror_clip_epsilon(),
            timestamps,
            indirect_args: None,
            draw_blocks: None,
            drawn_levels: 0,
            occlusion: None,
            occlusion_warm: false,
            ctx,
        })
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
        self.draw_plan(camera, depth, plan::Plan::Whole(mode))
    }

    /// Draws only `sets` in the direct view and through the first bounce — a cluster set culled
    /// per cluster against each pass's frustum, a polygon set as it is; deeper bounces
    /// frustum-culled — and waits for the GPU; no readback.
    pub fn draw_visible(&mut self, camera: &Camera, depth: u32, sets: &VisibleSet) -> Result<RasterStats> {
        self.draw_plan(camera, depth, plan::Plan::Sets(sets))
    }

    /// [`Renderer::draw_visible`] with the clusters each pass keeps then occlusion-culled on the
    /// GPU (a polygon set is drawn as it is).
    pub fn draw_visible_occluded(&mut self, camera: &Camera, depth: u32, sets: &VisibleSet) -> Result<RasterStats> {
        self.draw_plan(camera, depth, plan::Plan::OccludedSets(sets))
    }

    /// Per level, the (last mirror of the path, polygon id) pairs of the triangles the last
    /// occlusion frame drew through its occlusion test (`None`: the direct view; polygons drawn
    /// without the test, such as the direct view's mirrors, are not listed).
    pub fn occlusion_drawn(&self) -> Result<Vec<occlusion::DrawnPolygons>> {
        let o = self.occlusion.as_ref().ok_or_else(|| Error::Gpu("no occlusion frame drawn yet".into()))?;
        o.read_drawn(&self.ctx, &self.scene.draws.polygon_starts())
    }

    /// The last occlusion frame's depth pyramid (of the last level it was built for), level by
    /// level, row by row.
    pub fn occlusion_pyramid(&self) -> Result<Vec<Vec<f32>>> {
        let o = self.occlusion.as_ref().ok_or_else(|| Error::Gpu("no occlusion frame drawn yet".into()))?;
        let size = self.targets.as_ref().map_or((0, 0), |t| t.size);
        o.read_pyramid(&self.ctx, size)
    }

    /// Forgets what earlier occlusion frames saw: the next one starts from an empty history
    /// (phase 1 draws nothing, phase 2 tests against an empty pyramid and culls nothing).
    pub fn reset_occlusion_history(&mut self) {
        if let Some(o) = &mut self.occlusion {
            o.clear_history(&self.ctx.queue);
        }
        self.occlusion_warm = false;
    }
}
