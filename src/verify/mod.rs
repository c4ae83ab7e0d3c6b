//! Verification (first part of issue 6): per view, the error decomposition of overlay frames
//! (overlay vs tracer = total, brute vs tracer = rasterization, overlay vs brute = PVS pixel
//! error), the set miss rates of F and G by ray sampling against the tracer's from-region
//! visibility, and the frame speed-ups; a summary a CI can put thresholds on.
//!
//! Sets are read through [`crate::walk::PvsRuntime`]'s accessors, the same indexing the overlay
//! uses, so a wrong patch or mirror-patch index shows as a miss rate, not only as pixels. The
//! rays of an F beam start from free space in the cell (as the bake's eye points do): from
//! inside a wall they would see its inner faces, which no eye point sees.

pub mod occlusion;
pub mod plot;
pub mod snapshot;
pub mod sweep;

use std::collections::BTreeMap;

use glam::Vec3;
use serde::Serialize;

use crate::compare::tolerance::{ClassifyTolerance, Tolerances};
use crate::compare::{compare_and_classify, FrameComparison};
use crate::error::Result;
use crate::geometry::Camera;
use crate::pvs::cells::patch_rect;
use crate::pvs::mirrors::MirrorLayout;
use crate::scene::model::ViewSpec;
use crate::tracer::{inside_solid, trace_frame, visible_from_region, Region, RegionQuery};
use crate::util::{geometric_mean, Rng};
use crate::walk::{FrameMode, WalkRenderer};

use self::occlusion::{judge_occlusion, OcclusionJudgement};

#[derive(Clone, Copy, Debug)]
pub struct VerifyOptions {
    pub random_views: u32,
    pub seed: u64,
    pub size: (u32, u32),
    /// Sampled (cell, face patch) beams and (mirror cell, back patch) beams.
    pub set_samples: u32,
    pub rays_per_beam: u32,
    pub repeats: u32,
}

impl VerifyOptions {
    /// Feeds every option to `h` field by field (a cache key independent of `Debug`).
    pub fn hash_into(&self, h: &mut crate::util::ContentHasher) {
        let VerifyOptions { random_views, seed, size, set_samples, rays_per_beam, repeats } = *self;
        h.u32s(&[random_views, seed as u32, (seed >> 32) as u32, size.0, size.1, set_samples, rays_per_beam, repeats]);
    }
}

/// The error decomposition of one overlay frame (docs/CONVENTIONS.md's measures, one bounce).
#[derive(Clone, Debug, Serialize)]
pub struct ErrorDecomposition {
    /// Overlay against the ray tracer.
    pub total: FrameComparison,
    /// Brute force against the ray tracer.
    pub raster: FrameComparison,
    /// Overlay against brute force: what the sampled PVS missed.
    pub pvs: FrameComparison,
    /// Share of pixels whose ID differs between overlay and brute force in some layer.
    pub pvs_pixel_error: f64,
    /// Of those, the shares that are holes: the overlay shows nothing where brute force shows a
    /// polygon, or a farther polygon (overlay draws a subset of brute force with the same depth
    /// test, so a differing pixel can only show something farther, or nothing).
    #[serde(flatten)]
    pub holes: Holes,
}

/// Pixels where the overlay shows less than brute force, judged at the first layer they differ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Holes {
    /// Share of pixels where the overlay shows the background and brute force a polygon.
    pub hole_background: f64,
    /// Share of pixels where the overlay shows another (farther) polygon.
    pub hole_farther: f64,
}

impl Holes {
    /// The holes of `overlay` against `brute` (same size, same camera), and the share of pixels
    /// that differ in some layer — the PVS pixel error, since every differing pixel is a hole.
    pub fn of(brute: &crate::tracer::Frame, overlay: &crate::tracer::Frame) -> (Holes, f64) {
        let n = brute.ids.first().map_or(0, |l| l.len());
        let layers = brute.ids.len().max(overlay.ids.len());
        let at = |f: &crate::tracer::Frame, k: usize, i: usize| f.ids.get(k).map_or(0, |l| l[i]);
        let (mut background, mut farther) = (0usize, 0usize);
        for i in 0..n {
            if let Some(k) = (0..layers).find(|&k| at(brute, k, i) != at(overlay, k, i)) {
                if at(overlay, k, i) == crate::ids::BACKGROUND {
                    background += 1;
                } else {
                    farther += 1;
                }
            }
        }
        let n = n.max(1) as f64;
        let holes = Holes { hole_background: background as f64 / n, hole_farther: farther as f64 / n };
        (holes, (background + farther) as f64 / n)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ViewResult {
    pub view: String,
    pub eye: Vec3,
    pub target: Vec3,
    #[serde(flatten)]
    pub errors: ErrorDecomposition,
    pub overlay_seconds: f64,
    pub frustum_seconds: f64,
    pub brute_seconds: f64,
    /// The frame that draws exactly what the tracer sees (the limit of any culling).
    pub ideal_seconds: f64,
    /// The overlay with occlusion culling, and occlusion culling alone (their history: the
    /// frames before at the same camera).
    pub overlay_occlusion_seconds: f64,
    pub occlusion_seconds: f64,
    /// The overlay frame's CPU work, camera to submitted commands.
    pub overlay_cpu_seconds: f64,
    pub overlay_occlusion_cpu_seconds: f64,
    pub polygons_overlay: u64,
    pub polygons_overlay_occlusion: u64,
    pub polygons_occlusion: u64,
    /// The overlay + occlusion frame judged against the overlay's, occlusion alone against
    /// frustum culling's: false culls (the `occlusion` class) and ties.
    pub overlay_occlusion_judgement: OcclusionJudgement,
    pub occlusion_judgement: OcclusionJudgement,
    pub polygons_frustum: u64,
    pub polygons_brute: u64,
    pub polygons_ideal: u64,
    pub fallback: Option<crate::walk::visible::Fallback>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SetSample {
    /// "cell 44 patch 312" or "mirror wall cell (3, 4) back patch 17".
    pub beam: String,
    pub rays_hitting: u32,
    /// Share of the rays that hit something whose first hit is not in the baked set.
    pub miss_rate: f64,
    /// Share of the baked set's polygons that no ray saw.
    pub overestimation: f64,
    /// Missed polygons, most rays first (at most 8): (polygon, rays).
    pub missed: Vec<(u32, u32)>,
    /// Per missed polygon, the pixels it covers in the brute-force frames of the test views
    /// (all ID layers): how much a miss of it can cost on screen.
    pub missed_pixels: Vec<u64>,
}

#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct Summary {
    /// Mean over the views; a mean hides one holed frame, so the worst view stands beside it.
    pub pvs_pixel_error: f64,
    #[serde(default)]
    pub pvs_pixel_error_worst: f64,
    #[serde(default)]
    pub pvs_pixel_error_worst_view: String,
    /// Mean hole shares over the views (background / farther), and the worst view's total.
    #[serde(default, flatten)]
    pub holes: Holes,
    #[serde(default)]
    pub hole_worst: f64,
    pub set_miss_rate: f64,
    pub mirror_set_miss_rate: f64,
    pub overestimation: f64,
    /// Mean over views of the total's largest 3 × 3-unexplained share (reported, not a gate).
    pub unexplained_mismatch_rate: f64,
    /// Mean over views of the largest per-layer `real` share, overlay against the tracer: what
    /// nothing (no tie, edge or missing set entry) explains.
    #[serde(default)]
    pub real_mismatch_rate: f64,
    /// The same for brute force against the tracer (the rasteriser's own errors).
    #[serde(default)]
    pub raster_real_rate: f64,
    /// Mean over views of the largest per-layer `pvs` share, overlay against the tracer.
    #[serde(default)]
    pub pvs_class_rate: f64,
    pub flip_mean: f64,
    pub speedup_vs_brute: f64,
    pub speedup_vs_frustum: f64,
    /// Geometric means over the views of the overlay's frame time and polygons drawn over the
    /// ideal frame's: how far the PVS is from the limit.
    #[serde(default)]
    pub overlay_over_ideal_seconds: f64,
    #[serde(default)]
    pub overlay_over_ideal_polygons: f64,
    /// The largest overlay frame CPU time over the views (camera to submitted commands).
    #[serde(default)]
    pub overlay_cpu_seconds_max: f64,
    /// The largest share over the views of pixels an occlusion-culled frame (overlay +
    /// occlusion, or occlusion alone) changed by dropping a visible polygon: 0 by construction.
    #[serde(default)]
    pub occlusion_error: f64,
    /// Mean share of pixels the occlusion frames changed by coplanar ties (reported, not a gate).
    #[serde(default)]
    pub occlusion_tie_rate: f64,
    /// Geometric means over the views: frustum's frame time over the overlay + occlusion's and
    /// over occlusion alone's, and the overlay + occlusion's over ideal's.
    #[serde(default)]
    pub overlay_occlusion_vs_frustum: f64,
    #[serde(default)]
    pub occlusion_vs_frustum: f64,
    #[serde(default)]
    pub overlay_occlusion_over_ideal_seconds: f64,
    #[serde(default)]
    pub overlay_occlusion_cpu_seconds_max: f64,
    pub views: usize,
    pub bake_seconds: f64,
    /// Mean over the views of the polygons the overlay draws (direct and reflected): what the
    /// PVS costs at run time.
    #[serde(default)]
    pub polygons_drawn: f64,
}

#[derive(Serialize)]
pub struct VerifyReport {
    pub scene: String,
    pub summary: Summary,
    pub views: Vec<ViewResult>,
    pub direct_sets: Vec<SetSample>,
    pub mirror_sets: Vec<SetSample>,
    /// Per view, in `views` order; not serialized.
    #[serde(skip)]
    pub frames: Vec<ViewFrames>,
}

/// Seeded random views in the view region: eyes not inside solid geometry, any heading, pitch
/// within ±30°.
pub fn random_views(walk: &WalkRenderer, n: u32, seed: u64) -> Vec<(String, ViewSpec)> {
    let region = walk.world.scene.view_region;
    let mut rng = Rng::for_stream(seed, 0x7669_6577);
    let mut out = Vec::new();
    let mut tries = 0;
    while (out.len() as u32) < n && tries < 100 * n.max(1) {
        tries += 1;
        let eye = Vec3::new(
            rng.range_f32(region.min.x, region.max.x),
            rng.range_f32(region.min.y, region.max.y),
            rng.range_f32(region.min.z, region.max.z),
        );
        let (yaw, pitch) = (rng.range_f32(0.0, std::f32::consts::TAU), rng.range_f32(-0.5, 0.5));
        if inside_solid(walk.world, eye) {
            continue;
        }
        let dir = Vec3::new(yaw.cos() * pitch.cos(), pitch.sin(), yaw.sin() * pitch.cos());
        out.push((format!("random-{}", out.len()), ViewSpec { eye, target: eye + dir, up: Vec3::Y, vfov_deg: 60.0 }));
    }
    out
}

/// The frames a view was judged on (for the report's images).
pub struct ViewFrames {
    pub truth: crate::tracer::Frame,
    pub brute: crate::tracer::Frame,
    pub overlay: crate::tracer::Frame,
}

/// Renders `camera` with the tracer, brute force and overlay (one bounce) and decomposes the
/// overlay's error; also returns the frames and the overlay frame's statistics.
pub fn decompose_view(
    walk: &mut WalkRenderer,
    camera: &Camera,
) -> Result<(ErrorDecomposition, ViewFrames, crate::walk::FrameStats)> {
    let world = walk.world;
    let (truth, _) = trace_frame(world, camera, 1);
    let (brute, _) = walk.render(camera, 1, FrameMode::Brute)?;
    let (overlay, stats) = walk.render(camera, 1, FrameMode::Overlay)?;
    // The sets the overlay drew (the lookup is deterministic), for the `pvs` class.
    let sets = match walk.pvs.as_ref().map(|p| p.lookup(&world.scene, camera)) {
        Some(crate::walk::visible::Lookup::Sets(sets, _)) => Some(sets),
        _ => None,
    };
    let tol = classify_tolerance(world)?;
    let (holes, pvs_pixel_error) = Holes::of(&brute, &overlay);
    let errors = ErrorDecomposition {
        total: compare_and_classify(world, camera, 1, &truth, &overlay, sets.as_ref(), &tol)?,
        raster: compare_and_classify(world, camera, 1, &truth, &brute, None, &tol)?,
        pvs: compare_and_classify(world, camera, 1, &brute, &overlay, sets.as_ref(), &tol)?,
        pvs_pixel_error,
        holes,
    };
    Ok((errors, ViewFrames { truth, brute, overlay }, stats))
}

/// The classifier's tolerances beside the scene's manifest (defaults for generated scenes or
/// a manifest without `tolerances.toml`); a malformed or invalid file is an error (the
/// commands check it before any work), never silently replaced by the defaults.
fn classify_tolerance(world: &crate::world::World) -> Result<ClassifyTolerance> {
    match &world.scene.source {
        Some(m) => Tolerances::classify_beside(m),
        None => Ok(ClassifyTolerance::default()),
    }
}

fn verify_view(
    walk: &mut WalkRenderer,
    name: &str,
    view: &ViewSpec,
    o: &VerifyOptions,
) -> Result<(ViewResult, ViewFrames)> {
    let camera = view.camera(o.size.0, o.size.1, walk.world.scene.near);
    let (errors, frames, stats) = decompose_view(walk, &camera)?;
    walk.use_traced(&camera, &frames.truth);
    let modes = [
        FrameMode::Overlay,
        FrameMode::Frustum,
        FrameMode::OverlayOcclusion,
        FrameMode::Occlusion,
        FrameMode::Brute,
        FrameMode::Ideal,
    ];
    let (timed, _) = walk.timed_draws(&camera, 1, &modes, o.repeats)?;
    let [overlay, frustum, overlay_occlusion, occlusion, brute, ideal]: [crate::walk::FrameStats; 6] =
        timed.try_into().expect("one per mode");
    // Occlusion frames judged against the frames without occlusion culling, each with the
    // history of two frames before it at the same camera (the timing's).
    let steady = |walk: &mut WalkRenderer, mode: FrameMode| -> Result<crate::tracer::Frame> {
        walk.draw(&camera, 1, mode)?;
        walk.draw(&camera, 1, mode)?;
        Ok(walk.render(&camera, 1, mode)?.0)
    };
    let occluded = steady(walk, FrameMode::OverlayOcclusion)?;
    let overlay_occlusion_judgement = judge_occlusion(walk.world, &walk.renderer, &frames.overlay, &occluded)?;
    let (culled, _) = walk.render(&camera, 1, FrameMode::Frustum)?;
    let occluded = steady(walk, FrameMode::Occlusion)?;
    let occlusion_judgement = judge_occlusion(walk.world, &walk.renderer, &culled, &occluded)?;
    let result = ViewResult {
        view: name.to_string(),
        eye: view.eye,
        target: view.target,
        errors,
        overlay_seconds: overlay.frame_seconds,
        frustum_seconds: frustum.frame_seconds,
        brute_seconds: brute.frame_seconds,
        ideal_seconds: ideal.frame_seconds,
        overlay_occlusion_seconds: overlay_occlusion.frame_seconds,
        occlusion_seconds: occlusion.frame_seconds,
        overlay_cpu_seconds: overlay.cpu_seconds,
        overlay_occlusion_cpu_seconds: overlay_occlusion.cpu_seconds,
        polygons_overlay: stats.polygons_drawn,
        polygons_overlay_occlusion: overlay_occlusion.polygons_drawn,
        polygons_occlusion: occlusion.polygons_drawn,
        overlay_occlusion_judgement,
        occlusion_judgement,
        polygons_frustum: frustum.polygons_drawn,
        polygons_brute: brute.polygons_drawn,
        polygons_ideal: ideal.polygons_drawn,
        fallback: stats.fallback,
    };
    Ok((result, frames))
}

/// Compares a baked set, in the draw clusters the walkthrough draws for it, with the first hits
/// of dense rays through the same beam: a hit polygon is in the set when its cluster is.
fn set_sample(
    beam: String,
    hits: &BTreeMap<crate::ids::PolygonId, u32>,
    clusters: &roaring::RoaringBitmap,
    scene: &crate::scene::Scene,
) -> SetSample {
    let table = scene.clusters();
    let in_set = |id: crate::ids::PolygonId| clusters.contains(table.cluster_of(id));
    let total: u32 = hits.values().sum();
    let mut missed: Vec<(u32, u32)> = hits.iter().filter(|(id, _)| !in_set(**id)).map(|(id, n)| (id.0, *n)).collect();
    missed.sort_by_key(|m| std::cmp::Reverse(m.1));
    let missed_rays: u32 = missed.iter().map(|m| m.1).sum();
    let polygons_in_set: u64 = clusters.iter().map(|k| table.members(k).len() as u64).sum();
    let seen_in_set = hits.keys().filter(|id| in_set(**id)).count() as u64;
    missed.truncate(8);
    SetSample {
        beam,
        rays_hitting: total,
        miss_rate: if total == 0 { 0.0 } else { missed_rays as f64 / total as f64 },
        overestimation: if polygons_in_set == 0 { 0.0 } else { 1.0 - seen_in_set as f64 / polygons_in_set as f64 },
        missed,
        missed_pixels: Vec::new(),
    }
}

/// Runs the whole verification on the named views plus `random_views` seeded ones.
pub fn verify(walk: &mut WalkRenderer, o: &VerifyOptions, bake_seconds: f64) -> Result<VerifyReport> {
    let scene = &walk.world.scene;
    let mut views: Vec<(String, ViewSpec)> = scene.views.iter().map(|(k, v)| (k.clone(), *v)).collect();
    views.extend(random_views(walk, o.random_views, o.seed));
    let judged = views.iter().map(|(n, v)| verify_view(walk, n, v, o)).collect::<Result<Vec<_>>>()?;
    let (results, frames): (Vec<ViewResult>, Vec<ViewFrames>) = judged.into_iter().unzip();

    let runtime = walk.pvs.as_ref().expect("verify needs a PVS");
    let db = &runtime.db;
    let params = db.header.params;
    let layout = MirrorLayout::new(scene, params.mirror_grid, params.patch_grid);
    let grid = *runtime.grid();
    let g = params.face_grid;
    let mut rng = Rng::for_stream(o.seed, 0x7365_7473);
    let baked_cells: Vec<usize> = (0..grid.cell_count()).filter(|&c| db.cells[c].is_baked()).collect();
    let mut direct_sets = Vec::new();
    for k in 0..o.set_samples {
        if baked_cells.is_empty() {
            break;
        }
        let cell = baked_cells[rng.below(baked_cells.len() as u32) as usize];
        let patch = rng.below(6 * g * g);
        let target = patch_rect(&grid.view_box(cell, params.box_scale), g, patch);
        let vis = visible_from_region(
            walk.world,
            &RegionQuery {
                origins: Region::Box(grid.cell_bounds(cell)),
                target,
                rays: o.rays_per_beam,
                seed: o.seed ^ k as u64,
                beyond: None,
                free_origins: true,
            },
        );
        direct_sets.push(set_sample(
            format!("cell {cell} patch {patch}"),
            &vis.hits,
            runtime.patch_set(cell, patch as usize),
            scene,
        ));
    }
    let baked_mirrors: Vec<usize> = (0..db.mirrors.len()).filter(|&m| db.mirrors[m].baked).collect();
    let mut mirror_sets = Vec::new();
    for k in 0..o.set_samples {
        if baked_mirrors.is_empty() {
            break;
        }
        let m = baked_mirrors[rng.below(baked_mirrors.len() as u32) as usize];
        let mirror = &scene.mirrors[m];
        let p = rng.below(layout.patches_per_half_box());
        let nq = layout.mirror_grid;
        let (i, j) = (rng.below(nq), rng.below(nq));
        let target = mirror.rect.sub_rect(i, j, nq, nq);
        let vis = visible_from_region(
            walk.world,
            &RegionQuery {
                origins: Region::Rect(layout.back_patch_rect(mirror, p)),
                target,
                rays: o.rays_per_beam,
                seed: o.seed ^ (k as u64) << 20,
                beyond: Some((mirror.plane, m as u32)),
                free_origins: false,
            },
        );
        mirror_sets.push(set_sample(
            format!("mirror {} cell ({i}, {j}) back patch {p}", mirror.name),
            &vis.hits,
            runtime.mirror_set(m, p, i, j),
            scene,
        ));
    }

    // What each missed polygon covers in the test views (only missed ones are counted).
    let mut coverage: BTreeMap<u32, u64> =
        direct_sets.iter().chain(&mirror_sets).flat_map(|s| s.missed.iter().map(|&(id, _)| (id, 0))).collect();
    for f in &frames {
        for layer in &f.brute.ids {
            for id in layer {
                if let Some(n) = coverage.get_mut(id) {
                    *n += 1;
                }
            }
        }
    }
    for s in direct_sets.iter_mut().chain(mirror_sets.iter_mut()) {
        s.missed_pixels = s.missed.iter().map(|(id, _)| coverage.get(id).copied().unwrap_or(0)).collect();
    }
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        if n == 0 {
            0.0
        } else {
            s / n as f64
        }
    };
    let weighted = |s: &[SetSample]| {
        let total: f64 = s.iter().map(|x| x.rays_hitting as f64).sum();
        if total == 0.0 {
            0.0
        } else {
            s.iter().map(|x| x.miss_rate * x.rays_hitting as f64).sum::<f64>() / total
        }
    };
    let worst = results.iter().max_by(|a, b| a.errors.pvs_pixel_error.total_cmp(&b.errors.pvs_pixel_error));
    let summary = Summary {
        pvs_pixel_error: mean(&mut results.iter().map(|r| r.errors.pvs_pixel_error)),
        pvs_pixel_error_worst: worst.map_or(0.0, |r| r.errors.pvs_pixel_error),
        pvs_pixel_error_worst_view: worst.map_or(String::new(), |r| r.view.clone()),
        holes: Holes {
            hole_background: mean(&mut results.iter().map(|r| r.errors.holes.hole_background)),
            hole_farther: mean(&mut results.iter().map(|r| r.errors.holes.hole_farther)),
        },
        hole_worst: results
            .iter()
            .map(|r| r.errors.holes.hole_background + r.errors.holes.hole_farther)
            .fold(0.0, f64::max),
        set_miss_rate: weighted(&direct_sets),
        mirror_set_miss_rate: weighted(&mirror_sets),
        overestimation: mean(&mut direct_sets.iter().map(|s| s.overestimation)),
        unexplained_mismatch_rate: mean(&mut results.iter().map(|r| r.errors.total.max_unexplained_rate())),
        real_mismatch_rate: mean(&mut results.iter().map(|r| r.errors.total.max_real_rate().unwrap_or(0.0))),
        raster_real_rate: mean(&mut results.iter().map(|r| r.errors.raster.max_real_rate().unwrap_or(0.0))),
        pvs_class_rate: mean(
            &mut results.iter().map(|r| r.errors.total.classes.as_ref().map_or(0.0, |c| c.max_pvs_rate())),
        ),
        flip_mean: mean(&mut results.iter().map(|r| r.errors.total.flip_mean)),
        speedup_vs_brute: geometric_mean(results.iter().map(|r| r.brute_seconds / r.overlay_seconds)),
        speedup_vs_frustum: geometric_mean(results.iter().map(|r| r.frustum_seconds / r.overlay_seconds)),
        overlay_over_ideal_seconds: geometric_mean(results.iter().map(|r| r.overlay_seconds / r.ideal_seconds)),
        overlay_over_ideal_polygons: geometric_mean(
            results.iter().map(|r| r.polygons_overlay.max(1) as f64 / r.polygons_ideal.max(1) as f64),
        ),
        overlay_cpu_seconds_max: results.iter().map(|r| r.overlay_cpu_seconds).fold(0.0, f64::max),
        occlusion_error: results
            .iter()
            .flat_map(|r| [r.overlay_occlusion_judgement.false_cull_rate, r.occlusion_judgement.false_cull_rate])
            .fold(0.0, f64::max),
        occlusion_tie_rate: mean(
            &mut results.iter().flat_map(|r| [r.overlay_occlusion_judgement.tie_rate, r.occlusion_judgement.tie_rate]),
        ),
        overlay_occlusion_vs_frustum: geometric_mean(
            results.iter().map(|r| r.frustum_seconds / r.overlay_occlusion_seconds),
        ),
        occlusion_vs_frustum: geometric_mean(results.iter().map(|r| r.frustum_seconds / r.occlusion_seconds)),
        overlay_occlusion_over_ideal_seconds: geometric_mean(
            results.iter().map(|r| r.overlay_occlusion_seconds / r.ideal_seconds),
        ),
        overlay_occlusion_cpu_seconds_max: results.iter().map(|r| r.overlay_occlusion_cpu_seconds).fold(0.0, f64::max),
        views: results.len(),
        bake_seconds,
        polygons_drawn: mean(&mut results.iter().map(|r| r.polygons_overlay as f64)),
    };
    Ok(VerifyReport { scene: scene.name.clone(), summary, views: results, direct_sets, mirror_sets, frames })
}

/// The report's images for the `worst` views by PVS pixel error (and total error): per view
/// one PNG, overlay | brute force | ray tracer | direct-layer and reflected-layer ID
/// differences of overlay against brute force (red: a polygon the PVS lacks). Returns
/// (view, file name) pairs.
pub fn write_worst_view_images(
    report: &VerifyReport,
    dir: &std::path::Path,
    worst: usize,
) -> Result<Vec<(String, String)>> {
    let mut order: Vec<usize> = (0..report.views.len()).collect();
    order.sort_by(|&a, &b| {
        let (va, vb) = (&report.views[a], &report.views[b]);
        vb.errors
            .pvs_pixel_error
            .total_cmp(&va.errors.pvs_pixel_error)
            .then(vb.errors.total.max_unexplained_rate().total_cmp(&va.errors.total.max_unexplained_rate()))
    });
    let mut out = Vec::new();
    for &i in order.iter().take(worst) {
        let f = &report.frames[i];
        let (w, h) = (f.overlay.width, f.overlay.height);
        let (o, b, t) =
            (crate::output::srgb8(&f.overlay), crate::output::srgb8(&f.brute), crate::output::srgb8(&f.truth));
        // By class where classified (pvs magenta, real red, edge yellow, tie blue).
        let diff = |k: usize| match &report.views[i].errors.pvs.classes {
            Some(c) => crate::compare::class_difference_image(&f.brute, c, k),
            None => crate::compare::id_difference_image(&f.brute, &f.overlay, k),
        };
        let (d0, d1) = (diff(0), diff(1));
        let (sw, sh, px) = crate::output::sheet::tile(&[&o, &b, &t, &d0, &d1], w, h, 5, 1);
        let name = format!("views/{}.png", report.views[i].view);
        crate::output::write_png_rgb8(&dir.join(&name), sw, sh, &px)?;
        out.push((report.views[i].view.clone(), name));
    }
    Ok(out)
}
