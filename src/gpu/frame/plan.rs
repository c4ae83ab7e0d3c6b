//! Planning a raster frame, without the GPU: which mirror paths exist (a chain of mirrors seen
//! in one another; path 0 is the direct view), what pixels each can cover (scissors), which
//! levels are drawn and how they are composited, the planes that cull each path's clusters,
//! and each path's uniform block. `encode` turns the plan into passes.

use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec2, DVec3, Vec3};

use super::VisibleSet;
use crate::error::{Error, Result};
use crate::geometry::{box_outside, frustum_planes, Aabb, Camera, Plane, Rect3, NEAR_PLANE};

/// Most ID layers (direct + bounces) the raster core draws.
pub const MAX_LAYERS: usize = 5;
/// Most mirrors a scene may have (the uniform block's reflectance table).
pub const MAX_MIRRORS: usize = 64;
/// Most mirror paths in one frame, and per level (the stencil holds 8 bits; 0 is "none").
pub const MAX_PATHS: usize = 512;
pub const MAX_PATHS_PER_LEVEL: u32 = 255;

/// Pixel rectangle (x, y, width, height).
pub type Scissor = (u32, u32, u32, u32);

/// What one frame draws: the whole scene (culled or not), or caller-chosen sets.
#[derive(Clone, Copy)]
pub enum Plan<'a> {
    Whole(super::RasterMode),
    Sets(&'a VisibleSet),
    /// A cluster set whose clusters the GPU then tests against the frame's depth pyramid.
    OccludedSets(&'a VisibleSet),
}

impl<'a> Plan<'a> {
    pub fn culls(&self) -> bool {
        !matches!(self, Plan::Whole(super::RasterMode::Brute))
    }

    /// The caller's sets, if the plan draws sets.
    pub fn sets(&self) -> Option<&'a VisibleSet> {
        match *self {
            Plan::Sets(sets) | Plan::OccludedSets(sets) => Some(sets),
            Plan::Whole(_) => None,
        }
    }

    /// Whether the clusters a path keeps go to the GPU's occlusion test (`occlusion` frames,
    /// and overlay frames with occlusion culling; a polygon set is drawn as it is).
    pub fn occludes(&self) -> bool {
        match *self {
            Plan::Whole(mode) => mode == super::RasterMode::Occlusion,
            Plan::OccludedSets(sets) => sets.unit == super::SetUnit::Clusters,
            Plan::Sets(_) => false,
        }
    }
}

/// A mirror as the frame needs it.
#[derive(Clone, Copy, Debug)]
pub struct FrameMirror {
    pub plane: Plane,
    pub reflectance: f32,
    pub rect: Rect3,
}

impl FrameMirror {
    pub fn of_scene(scene: &crate::scene::Scene) -> Vec<FrameMirror> {
        scene.mirrors.iter().map(|m| FrameMirror { plane: m.plane, reflectance: m.reflectance, rect: m.rect }).collect()
    }
}

/// A chain of mirrors: path 0 is the direct view.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorPath {
    pub parent: usize,
    pub mirror: Option<usize>,
    pub level: usize,
    /// World → unfolded world (the composed reflections).
    pub unfold: DMat4,
    /// The eye mirrored through the path's mirrors.
    pub eye: DVec3,
    /// Stencil reference within its level (1..=255).
    pub stencil: u32,
    /// Pixels the path can cover: the bounds of its mirror's projected rectangle (the whole
    /// frame for the direct view and where the rectangle reaches behind the eye).
    pub scissor: Scissor,
}

/// Conservative pixel bounds of the projection of `corners`; the whole frame if any corner is
/// not in front of the eye.
pub fn projected_bounds(clip: &DMat4, corners: &[Vec3; 4], width: u32, height: u32) -> Scissor {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for c in corners {
        let p = *clip * c.as_dvec3().extend(1.0);
        if p.w <= 1e-9 {
            return (0, 0, width, height);
        }
        let ndc = DVec2::new(p.x / p.w, p.y / p.w);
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
pub fn bounding_scissor(rects: impl Iterator<Item = Scissor>) -> Scissor {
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

pub fn intersect_scissor(a: Scissor, b: Scissor) -> Scissor {
    let (x0, y0) = (a.0.max(b.0), a.1.max(b.1));
    let (x1, y1) = ((a.0 + a.2).min(b.0 + b.2), (a.1 + a.3).min(b.1 + b.3));
    (x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0))
}

/// The mirror paths to draw, level by level (path 0 is the direct view). A path (q, m) exists
/// when q's eye is on m's front side, m is not q's own mirror, (culling) m's rectangle is not
/// outside q's frustum and (a visible set) m has a reflected set at level 1.
pub fn mirror_paths(
    mirrors: &[FrameMirror],
    camera: &Camera,
    depth: usize,
    plan: Plan,
    view_proj: DMat4,
) -> Result<Vec<MirrorPath>> {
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
            for (m, mirror) in mirrors.iter().enumerate() {
                let parent = &paths[q];
                if parent.mirror == Some(m) {
                    continue;
                }
                // A mirror reflects only towards its front side.
                if mirror.plane.signed_distance_f64(parent.eye) <= 0.0 {
                    continue;
                }
                if let (Some(sets), 1) = (plan.sets(), level) {
                    if !sets.reflected.iter().any(|(rm, _)| rm.index() == m) {
                        continue;
                    }
                }
                let corners = mirror.rect.corners();
                if plan.culls()
                    && box_outside(&frustum_planes(&(view_proj * parent.unfold)), &Aabb::from_points(&corners))
                {
                    continue;
                }
                stencil += 1;
                if stencil > MAX_PATHS_PER_LEVEL {
                    return Err(Error::Param {
                        field: "depth",
                        message: format!(
                            "more than {MAX_PATHS_PER_LEVEL} mirror paths at bounce {level}: draw fewer bounces"
                        ),
                    });
                }
                let r = mirror.plane.reflection_matrix_f64();
                let scissor = intersect_scissor(
                    projected_bounds(&(view_proj * parent.unfold), &corners, camera.width, camera.height),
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
        return Err(Error::Param {
            field: "depth",
            message: format!("{} mirror paths exceed the raster core's {MAX_PATHS}: draw fewer bounces", paths.len()),
        });
    }
    Ok(paths)
}

/// How a frame's levels are drawn and composited.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelPlan {
    /// ID layers drawn: levels without mirror paths are skipped.
    pub levels: usize,
    /// The pixels a reflection can reach: the level-1 paths' scissors together.
    pub mirror_bounds: Scissor,
    /// Some level-1 path covers a pixel.
    pub mirrors_in_sight: bool,
    /// One bounce (the paper's frames): the reflected pass composites into the colour itself.
    pub in_place: bool,
    /// More than one bounce: a composite pass rewrites `mirror_bounds`.
    pub composite: bool,
    /// Per mirror, the stencil value of its level-1 path (0: none), written by the direct pass
    /// (the nearest fragment writes last, so a pixel ends with its visible surface's value).
    pub mirror_stencil: Vec<u32>,
}

impl LevelPlan {
    pub fn new(paths: &[MirrorPath], mirror_count: usize) -> LevelPlan {
        let levels = 1 + paths.iter().map(|p| p.level).max().unwrap_or(0);
        let mirror_bounds = bounding_scissor(paths.iter().filter(|p| p.level == 1).map(|p| p.scissor));
        let mirrors_in_sight = levels > 1 && mirror_bounds.2 > 0 && mirror_bounds.3 > 0;
        let in_place = levels == 2;
        let mut mirror_stencil = vec![0u32; mirror_count];
        for path in paths.iter().filter(|p| p.level == 1) {
            mirror_stencil[path.mirror.expect("level-1 paths have a mirror")] = path.stencil;
        }
        LevelPlan {
            levels,
            mirror_bounds,
            mirrors_in_sight,
            in_place,
            composite: mirrors_in_sight && !in_place,
            mirror_stencil,
        }
    }

    /// The paths of `level`, in order.
    pub fn paths_of(paths: &[MirrorPath], level: usize) -> Vec<usize> {
        (0..paths.len()).filter(|&p| paths[p].level == level).collect()
    }
}

/// The planes (n·x + d ≥ 0 inside) that bound what path `path` can show: its (virtual)
/// frustum, for a reflection also what lies beyond its mirror's plane and inside its scissor
/// (the mirror's projected rectangle). A box wholly outside one of them cannot reach a pixel the
/// path draws, so culling by them never removes a visible surface. A reflection leaves out the
/// frustum's four side planes: in front of the near plane w ≥ near > 0 (clip z is the near
/// distance), and there the scissor's planes, inside the frame, imply them — four plane tests
/// less for each cluster its scissor cuts.
pub fn culling_planes(path: &MirrorPath, mirrors: &[FrameMirror], view_proj: DMat4, size: (u32, u32)) -> Vec<[f64; 4]> {
    let clip = view_proj * path.unfold;
    let frustum = frustum_planes(&clip);
    match path.mirror {
        None => frustum,
        Some(m) => {
            let mut planes = vec![frustum[NEAR_PLANE], mirrors[m].plane.equation_f64()];
            planes.extend(scissor_planes(&clip, path.scissor, size));
            planes
        }
    }
}

/// The four clip-space planes of the pixel rectangle `scissor` of a `size` frame under `clip`:
/// NDC x between the rectangle's left and right edges, NDC y (up) between its bottom and top.
pub fn scissor_planes(clip: &DMat4, scissor: Scissor, size: (u32, u32)) -> [[f64; 4]; 4] {
    let r = |i: usize| glam::DVec4::new(clip.x_axis[i], clip.y_axis[i], clip.z_axis[i], clip.w_axis[i]);
    let (r0, r1, r3) = (r(0), r(1), r(3));
    let (x, y, w, h) = scissor;
    let (fw, fh) = (size.0.max(1) as f64, size.1.max(1) as f64);
    let x0 = 2.0 * x as f64 / fw - 1.0;
    let x1 = 2.0 * (x + w) as f64 / fw - 1.0;
    let y_top = 1.0 - 2.0 * y as f64 / fh;
    let y_bottom = 1.0 - 2.0 * (y + h) as f64 / fh;
    [r0 - r3 * x0, r3 * x1 - r0, r1 - r3 * y_bottom, r3 * y_top - r1].map(|p| p.to_array())
}

/// What one path draws: index ranges drawn as they are, and (occlusion culling) the clusters
/// the GPU tests against the depth pyramid before drawing them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathWork {
    pub ranges: Vec<crate::gpu::chunks::IndexRun>,
    /// The polygons `ranges` hold.
    pub polygons: u64,
    /// Chunk (cluster) ids for the occlusion test, ascending, and the indices they hold.
    pub occluded: Vec<u32>,
    pub occluded_indices: u64,
}

/// What `path` draws under `plan`: the whole scene (brute force), the clusters inside its
/// culling planes — of the whole scene (frustum culling, and levels below a set's), or of its set
/// (PVS ∩ frustum) — or a polygon set as it is (the ideal frame); the direct view's in stencil
/// order. Where the plan occludes, the kept clusters go to the occlusion test instead of the
/// ranges, but for the direct view's mirrors, which mark the stencil and are always drawn. Work
/// in proportion to the clusters tested and the ranges made (polygons only for a polygon set).
pub fn path_work(
    draws: &crate::gpu::upload::DrawIndex,
    mirrors: &[FrameMirror],
    path: &MirrorPath,
    plan: Plan,
    view_proj: DMat4,
    size: (u32, u32),
) -> PathWork {
    use crate::gpu::chunks::{chunk_ids_inside_grouped, push_merged, runs_inside_grouped, IndexRun};
    let (chunks, groups) = (&draws.chunks, &draws.groups);
    let planes = || culling_planes(path, mirrors, view_proj, size);
    let set = match plan.sets() {
        Some(sets) if path.level <= 1 => sets.ids(path.mirror).map(|ids| (sets.unit, ids)),
        _ => None,
    };
    let mut work = PathWork::default();
    match (plan, set) {
        (Plan::Whole(super::RasterMode::Brute), _) => {
            work.ranges = draws.runs.clone();
            work.polygons = draws.drawn_polygons as u64;
        }
        (_, Some((super::SetUnit::Polygons, ids))) => {
            (work.ranges, work.polygons) = draws.polygon_ranges(ids.iter().copied());
        }
        (_, set) if !plan.occludes() => {
            let ids = set.map(|(_, ids)| ids);
            work.polygons = runs_inside_grouped(chunks, groups, ids, &planes(), &mut work.ranges);
        }
        (_, set) => {
            let ids = set.map(|(_, ids)| ids);
            work.occluded_indices = chunk_ids_inside_grouped(chunks, groups, ids, &planes(), &mut work.occluded);
            if path.level == 0 {
                // The direct view's mirrors mark the stencil: drawn as ranges, in index order.
                let mut found = Vec::new();
                for &k in &draws.mirror_chunks {
                    if let Ok(at) = work.occluded.binary_search(&k) {
                        found.push(at);
                        let c = &chunks[k as usize];
                        work.occluded_indices -= c.index_count as u64;
                        work.polygons += c.polygons as u64;
                        push_merged(
                            &mut work.ranges,
                            IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror },
                        );
                    }
                }
                for &at in found.iter().rev() {
                    work.occluded.remove(at);
                }
            }
        }
    }
    if path.level == 0 {
        work.ranges = in_stencil_order(std::mem::take(&mut work.ranges));
    }
    work
}

/// Triangles a level's occlusion candidates must hold per pixel of its paths' scissors for the
/// occlusion test to run there: below it, the pyramid, the selection passes and the second
/// scene pass cost more than the triangles they could cull (measured: benches/README.md,
/// "Occlusion culling"; 0.1 was tried with the per-triangle test and lost on the small scenes,
/// "Occlusion per triangle").
pub const OCCLUSION_MIN_TRIANGLES_PER_PIXEL: f64 = 0.5;

/// Where occlusion culling cannot pay — a level whose candidates hold fewer triangles than
/// `min_per_pixel` (by default [`OCCLUSION_MIN_TRIANGLES_PER_PIXEL`]) per pixel its paths
/// cover — moves the level's candidates
/// back into its paths' ranges, as a frame without occlusion culling draws them. Returns, per
/// level up to `levels`, whether it was skipped (a level without candidates is not).
pub fn skip_unpaying_occlusion(
    works: &mut [PathWork],
    paths: &[MirrorPath],
    chunks: &[crate::gpu::chunks::Chunk],
    levels: usize,
    size: (u32, u32),
    min_per_pixel: f64,
) -> Vec<bool> {
    use crate::gpu::chunks::{push_merged, IndexRun};
    let frame = size.0 as f64 * size.1 as f64;
    (0..levels)
        .map(|level| {
            let at_level = || paths.iter().zip(works.iter()).filter(|(p, _)| p.level == level);
            let triangles: u64 = at_level().map(|(_, w)| w.occluded_indices / 3).sum();
            let pixels: f64 = at_level().map(|(p, _)| p.scissor.2 as f64 * p.scissor.3 as f64).sum::<f64>().min(frame);
            let skip = triangles > 0 && (triangles as f64) < min_per_pixel * pixels;
            if skip {
                for (path, work) in paths.iter().zip(works.iter_mut()).filter(|(p, _)| p.level == level) {
                    let mut ranges = Vec::new();
                    for &id in &work.occluded {
                        let c = &chunks[id as usize];
                        work.polygons += c.polygons as u64;
                        push_merged(
                            &mut ranges,
                            IndexRun { first: c.first_index, count: c.index_count, mirror: c.mirror },
                        );
                    }
                    ranges.append(&mut work.ranges);
                    work.ranges = if path.level == 0 { in_stencil_order(ranges) } else { ranges };
                    work.occluded.clear();
                    work.occluded_indices = 0;
                }
            }
            skip
        })
        .collect()
}

/// `ranges` grouped by the stencil value the direct view draws them with — ordinary polygons,
/// then each mirror's — each group in index order (a stable sort: work per range only).
pub fn in_stencil_order(mut ranges: Vec<crate::gpu::chunks::IndexRun>) -> Vec<crate::gpu::chunks::IndexRun> {
    ranges.sort_by_key(|r| r.mirror.map_or(0, |m| m + 1));
    ranges
}

/// One path's uniform block (`Draw` in draw.wgsl), one dynamic-offset block per path.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct DrawUniform {
    pub clip_from_world: [[f32; 4]; 4],
    /// The plane reflected geometry must lie beyond (n, −n·p − ε); (0, 0, 0, 1) for none.
    pub clip_plane: [f32; 4],
    /// Parent path, mirror + 1 (0: none), the path's index, its level.
    pub params: [u32; 4],
    /// Per mirror, its reflectance where the path's eye is in front of it, else 0 (a mirror
    /// seen from behind is an ordinary surface).
    pub mirror_reflectance: [[f32; 4]; MAX_MIRRORS / 4],
    /// The scene's background (the direct pass writes layer 0 already composited).
    pub background: [f32; 4],
    /// The path's scissor (x, y, width, height): the occlusion test clamps a cluster's pixels
    /// to it.
    pub scissor: [u32; 4],
    pub _pad: [f32; 32],
}
const _: () = assert!(crate::gpu::uniforms::is_aligned_block::<DrawUniform>());

/// Every path's uniform block.
pub fn draw_uniforms(
    mirrors: &[FrameMirror],
    clip_epsilon: f32,
    background: Vec3,
    paths: &[MirrorPath],
    view_proj: DMat4,
) -> Vec<DrawUniform> {
    paths
        .iter()
        .enumerate()
        .map(|(p, path)| {
            let clip_plane = match path.mirror {
                Some(m) => {
                    let pl = mirrors[m].plane;
                    let n = pl.normal;
                    [n.x, n.y, n.z, -n.dot(pl.point) - clip_epsilon]
                }
                None => [0.0, 0.0, 0.0, 1.0],
            };
            let mirror_plus_one = path.mirror.map_or(0, |m| m as u32 + 1);
            let mut mirror_reflectance = [[0.0; 4]; MAX_MIRRORS / 4];
            for (m, mirror) in mirrors.iter().enumerate() {
                // The front-side rule of `mirror_paths`.
                if mirror.plane.signed_distance_f64(path.eye) > 0.0 {
                    mirror_reflectance[m / 4][m % 4] = mirror.reflectance;
                }
            }
            DrawUniform {
                clip_from_world: (view_proj * path.unfold).as_mat4().to_cols_array_2d(),
                clip_plane,
                params: [path.parent as u32, mirror_plus_one, p as u32, path.level as u32],
                mirror_reflectance,
                background: background.extend(0.0).to_array(),
                scissor: [path.scissor.0, path.scissor.1, path.scissor.2, path.scissor.3],
                _pad: [0.0; 32],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::RasterMode;
    use crate::ids::{MirrorId, PolygonId};

    /// Two unit mirrors facing each other along z, at z = −1 (facing +z) and z = +1 (facing −z).
    fn facing_mirrors() -> Vec<FrameMirror> {
        let mirror = |z: f32, n: f32| FrameMirror {
            plane: Plane::new(Vec3::new(0.0, 0.0, z), Vec3::new(0.0, 0.0, n)),
            reflectance: 0.5,
            rect: Rect3::new(Vec3::new(-0.5, -0.5, z), Vec3::X, Vec3::Y),
        };
        vec![mirror(-1.0, 1.0), mirror(1.0, -1.0)]
    }

    fn camera(eye: Vec3, target: Vec3) -> Camera {
        Camera { eye, target, up: Vec3::Y, vfov_deg: 60.0, width: 64, height: 48, near: 0.01 }
    }

    #[test]
    fn facing_mirrors_make_one_path_per_mirror_and_level() {
        let (mirrors, cam) = (facing_mirrors(), camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)));
        let paths = mirror_paths(&mirrors, &cam, 3, Plan::Whole(RasterMode::Brute), cam.view_projection_f64()).unwrap();
        // Level 1: both mirrors (the eye is in front of both); level 2 and 3: alternate mirrors.
        let shape: Vec<(usize, Option<usize>, usize)> = paths.iter().map(|p| (p.level, p.mirror, p.parent)).collect();
        assert_eq!(
            shape,
            vec![
                (0, None, 0),
                (1, Some(0), 0),
                (1, Some(1), 0),
                (2, Some(1), 1),
                (2, Some(0), 2),
                (3, Some(0), 3),
                (3, Some(1), 4)
            ]
        );
        // Stencil values count from 1 within each level.
        assert_eq!(paths.iter().map(|p| p.stencil).collect::<Vec<_>>(), vec![0, 1, 2, 1, 2, 1, 2]);
        // Path (0): the eye mirrored in z = −1 is at z = −2; then in z = +1 at z = 4.
        assert!((paths[1].eye - DVec3::new(0.0, 0.0, -2.0)).length() < 1e-12);
        assert!((paths[3].eye - DVec3::new(0.0, 0.0, 4.0)).length() < 1e-12);
    }

    #[test]
    fn a_mirror_seen_from_behind_makes_no_path() {
        let mirrors = facing_mirrors();
        let cam = camera(Vec3::new(0.0, 0.0, -3.0), Vec3::new(0.0, 0.0, -4.0));
        let paths = mirror_paths(&mirrors, &cam, 2, Plan::Whole(RasterMode::Brute), cam.view_projection_f64()).unwrap();
        // Behind both mirrors' front sides? z = −3 is behind mirror 0 (faces +z) and in front of
        // mirror 1 (faces −z).
        assert_eq!(paths.iter().filter(|p| p.level == 1).map(|p| p.mirror).collect::<Vec<_>>(), vec![Some(1)]);
    }

    #[test]
    fn culling_drops_a_mirror_outside_the_frustum_but_brute_force_keeps_it() {
        let mirrors = facing_mirrors();
        // Looking along +x: neither mirror is in the frustum.
        let cam = camera(Vec3::ZERO, Vec3::X);
        let vp = cam.view_projection_f64();
        let culled = mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Frustum), vp).unwrap();
        assert_eq!(culled.len(), 1);
        let brute = mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Brute), vp).unwrap();
        assert_eq!(brute.len(), 3);
        // Looking at mirror 0 (mirror 1 is behind the eye and culled): a visible set decides
        // level 1, so a set for mirror 1 alone gives no path, a set for mirror 0 gives its path.
        let cam = camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let vp = cam.view_projection_f64();
        let levels = |m: u32| {
            let sets = VisibleSet::of_polygons(vec![], vec![(MirrorId(m), vec![PolygonId(3)])]);
            mirror_paths(&mirrors, &cam, 1, Plan::Sets(&sets), vp).unwrap().iter().map(|p| p.mirror).collect::<Vec<_>>()
        };
        assert_eq!(levels(1), vec![None]);
        assert_eq!(levels(0), vec![None, Some(0)]);
    }

    #[test]
    fn scissor_of_a_mirror_in_view_is_its_projected_rectangle_with_a_pixel_margin() {
        let (mirrors, cam) = (facing_mirrors(), camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)));
        let paths = mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Brute), cam.view_projection_f64()).unwrap();
        // The mirror at distance 1 spans ±0.5 in x and y; tan(30°) = 0.577 is the frame's
        // half-height, so it covers x ∈ 32 ± 32·0.5/(0.577·64/48), y ∈ 24 ± 24·0.5/0.577.
        let (x, y, w, h) = paths[1].scissor;
        let (half_w, half_h) = (32.0 * 0.5 / (0.57735 * 64.0 / 48.0), 24.0 * 0.5 / 0.57735);
        assert_eq!((x, y), ((32.0 - half_w - 1.0f64).floor() as u32, (24.0 - half_h - 1.0f64).floor() as u32));
        assert_eq!((w, h), (64 - 2 * x, 48 - 2 * y));
        // The mirror behind the eye covers nothing on screen but keeps the full frame (a corner
        // behind the eye), cut to its parent's.
        assert_eq!(paths[2].scissor, (0, 0, 64, 48));
    }

    #[test]
    fn scissor_helpers() {
        assert_eq!(intersect_scissor((0, 0, 10, 10), (5, 5, 10, 10)), (5, 5, 5, 5));
        assert_eq!(intersect_scissor((0, 0, 4, 4), (5, 5, 10, 10)).2, 0);
        assert_eq!(bounding_scissor([(2, 3, 4, 5), (10, 1, 2, 2), (0, 0, 0, 9)].into_iter()), (2, 1, 10, 7));
        assert_eq!(bounding_scissor(std::iter::empty()), (0, 0, 0, 0));
    }

    #[test]
    fn level_plan_composites_in_place_for_one_bounce_only() {
        let (mirrors, cam) = (facing_mirrors(), camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)));
        let vp = cam.view_projection_f64();
        let one = LevelPlan::new(&mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Brute), vp).unwrap(), 2);
        assert_eq!((one.levels, one.in_place, one.composite), (2, true, false));
        assert_eq!(one.mirror_stencil, vec![1, 2]);
        let three = LevelPlan::new(&mirror_paths(&mirrors, &cam, 3, Plan::Whole(RasterMode::Brute), vp).unwrap(), 2);
        assert_eq!((three.levels, three.in_place, three.composite), (4, false, true));
        let none = LevelPlan::new(&mirror_paths(&[], &cam, 3, Plan::Whole(RasterMode::Brute), vp).unwrap(), 0);
        assert_eq!((none.levels, none.mirrors_in_sight, none.composite), (1, false, false));
    }

    #[test]
    fn ranges_are_grouped_by_mirror_in_index_order() {
        use crate::gpu::chunks::IndexRun;
        let run = |first, mirror| IndexRun { first, count: 3, mirror };
        let ranges = vec![run(0, None), run(30, Some(1)), run(6, None), run(21, Some(0)), run(27, Some(0))];
        let firsts: Vec<u32> = in_stencil_order(ranges).iter().map(|r| r.first).collect();
        assert_eq!(firsts, vec![0, 6, 21, 27, 30]);
    }

    #[test]
    fn a_reflection_culls_outside_its_scissor_and_behind_its_mirror() {
        let (mirrors, cam) = (facing_mirrors(), camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)));
        let vp = cam.view_projection_f64();
        let paths = mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Frustum), vp).unwrap();
        let size = (cam.width, cam.height);
        let direct = culling_planes(&paths[0], &mirrors, vp, size);
        let reflected = culling_planes(&paths[1], &mirrors, vp, size);
        assert_eq!((direct.len(), reflected.len()), (5, 6));
        assert_eq!(reflected[0], frustum_planes(&(vp * paths[1].unfold))[NEAR_PLANE]);
        let small = |c: Vec3| Aabb::new(c - 0.01, c + 0.01);
        // Mirror 0 (z = -1, facing +z, ±0.5 wide): the virtual eye is at z = -2 and sees what
        // lies in front of the mirror, through the mirror's rectangle.
        let through = small(Vec3::new(0.0, 0.0, 1.0));
        assert!(!box_outside(&reflected, &through), "seen through the middle of the mirror");
        // Inside the full virtual frustum but outside the mirror's rectangle on screen.
        let beside = small(Vec3::new(2.5, 0.0, 2.0));
        assert!(!box_outside(&frustum_planes(&(vp * paths[1].unfold)), &beside));
        assert!(box_outside(&reflected, &beside), "outside the scissor");
        // Behind the mirror's plane.
        assert!(box_outside(&reflected, &small(Vec3::new(0.0, 0.0, -1.5))));
        // Every point the reflection's planes keep is inside the frustum's side planes too (which
        // it leaves out): random points, some of them kept.
        let frustum = frustum_planes(&(vp * paths[1].unfold));
        let mut rng = crate::util::Rng::new(5);
        let mut kept = 0;
        for _ in 0..20_000 {
            let p = Vec3::new(rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 8.0 - 4.0);
            let point = Aabb::new(p, p);
            if !box_outside(&reflected, &point) {
                kept += 1;
                assert!(!box_outside(&frustum, &point), "{p} kept outside the frustum");
            }
        }
        assert!(kept > 100, "{kept}");
        // The scissor's planes keep every point whose pixel is inside it.
        let (x, y, w, h) = paths[1].scissor;
        let planes = scissor_planes(&(vp * paths[1].unfold), paths[1].scissor, size);
        for (px, py) in [(x as f64 + 0.5, y as f64 + 0.5), ((x + w) as f64 - 0.5, (y + h) as f64 - 0.5)] {
            let ndc = glam::DVec4::new(2.0 * px / 64.0 - 1.0, 1.0 - 2.0 * py / 48.0, 0.5, 1.0);
            let world = (vp * paths[1].unfold).inverse() * ndc;
            let p = (world / world.w).truncate().as_vec3();
            assert!(!box_outside(&planes, &small(p)), "pixel ({px}, {py}) is inside");
        }
    }

    #[test]
    fn draw_uniforms_carry_the_clip_plane_and_front_side_reflectance() {
        let (mirrors, cam) = (facing_mirrors(), camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)));
        let vp = cam.view_projection_f64();
        let paths = mirror_paths(&mirrors, &cam, 1, Plan::Whole(RasterMode::Brute), vp).unwrap();
        let u = draw_uniforms(&mirrors, 1e-3, Vec3::new(0.1, 0.2, 0.3), &paths, vp);
        assert_eq!(u[0].clip_plane, [0.0, 0.0, 0.0, 1.0]);
        // Mirror 0: n = +z through z = −1: n·x − n·p − ε = z + 1 − ε.
        assert_eq!(u[1].clip_plane, [0.0, 0.0, 1.0, 1.0 - 1e-3]);
        assert_eq!(u[1].params, [0, 1, 1, 1]);
        // The direct eye is in front of both mirrors; path 1's eye (z = −2) only of mirror 1.
        assert_eq!(&u[0].mirror_reflectance[0][..2], &[0.5, 0.5]);
        assert_eq!(&u[1].mirror_reflectance[0][..2], &[0.0, 0.5]);
        assert_eq!(u[2].background, [0.1, 0.2, 0.3, 0.0]);
    }
}
