//! Ground-truth frames: one ray per pixel centre, mirror bounces to a maximum depth,
//! `L = (1 − k_r)·D + k_r·L_reflected`; ID layers (layer k = polygon seen at bounce k).

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::geometry::Camera;
use crate::ids::BACKGROUND;
use crate::scene::NO_MIRROR;
use crate::world::World;

/// Bounces the tracer follows at most: beyond this a mirror chain's contribution is below any
/// reflectance's 64th power, and each bounce is an ID layer per pixel.
pub const MAX_TRACE_DEPTH: u32 = 64;

/// Refuses a depth above [`MAX_TRACE_DEPTH`], or a frame whose colour and ID layers (and their
/// encoded copies) would not fit in memory, before anything is traced.
pub fn check_trace(camera: &Camera, depth: u32) -> crate::Result<()> {
    if depth > MAX_TRACE_DEPTH {
        return Err(crate::Error::Param {
            field: "depth",
            message: format!("{depth}: at most {MAX_TRACE_DEPTH} bounces"),
        });
    }
    crate::budget::check_frame("size", camera.width, camera.height, depth + 1)
}

/// A rendered frame (from the tracer or the GPU): linear colour and ID layers.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Linear RGB, row-major from the top row.
    pub color: Vec<Vec3>,
    /// `ids[k][pixel]`: polygon seen at bounce k (layer 0 = direct), 0 = nothing.
    pub ids: Vec<Vec<u32>>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct TraceStats {
    pub rays: u64,
    pub seconds: f64,
    pub mrays_per_second: f64,
    pub threads: usize,
}

/// Traces one camera path; writes the polygon seen at each bounce into `layers` (which must
/// be zeroed, length = max_depth + 1) and returns the radiance and the number of rays cast.
#[inline(always)]
pub fn trace_path(
    world: &World,
    mut origin: Vec3,
    mut dir: Vec3,
    mut tmin: f32,
    max_depth: u32,
    layers: &mut [u32],
) -> (Vec3, u32) {
    let scene = &world.scene;
    let background = scene.shading.background;
    let mut radiance = Vec3::ZERO;
    let mut weight = 1.0f32;
    let mut skip = NO_MIRROR;
    let mut rays = 0;
    for depth in 0..=max_depth {
        rays += 1;
        let Some(hit) = world.bvh.closest_hit(origin, dir, tmin, f32::INFINITY, skip) else {
            layers[depth as usize] = BACKGROUND;
            radiance += weight * background;
            break;
        };
        layers[depth as usize] = hit.polygon.0;
        let point = origin + dir * hit.t;
        let diffuse = world.diffuse_at(&hit, point);
        match scene.mirror_of(hit.polygon) {
            // Only the front (normal) side reflects; the back of a mirror is plain diffuse.
            Some(m) if dir.dot(scene.mirrors[m].plane.normal) < 0.0 => {
                let mirror = &scene.mirrors[m];
                let kr = mirror.reflectance;
                radiance += weight * (1.0 - kr) * diffuse;
                weight *= kr;
                if depth == max_depth {
                    radiance += weight * background;
                    break;
                }
                // Robust bounce: restart on the hit point with t ≥ 0, excluding the whole
                // (planar) mirror, so rounding can neither re-hit it nor skip what touches it.
                origin = point;
                dir = mirror.plane.reflect_dir(dir);
                skip = m as u32;
                tmin = beyond_mirror_tmin(world, &mirror.plane, origin, dir);
            }
            _ => {
                radiance += weight * diffuse;
                break;
            }
        }
    }
    (radiance, rays)
}

/// Start of a reflected ray: only what lies beyond the mirror plane by
/// [`crate::scene::Scene::mirror_clip_epsilon`] counts (the same clip the rasteriser applies), so
/// coplanar duplicates never show and what touches the mirror is not skipped.
#[inline]
pub fn beyond_mirror_tmin(world: &World, plane: &crate::geometry::Plane, origin: Vec3, dir: Vec3) -> f32 {
    let eps = world.scene.mirror_clip_epsilon();
    let towards = dir.dot(plane.normal);
    if towards <= 0.0 {
        return 0.0;
    }
    ((eps - plane.signed_distance(origin)) / towards).max(0.0)
}

/// Renders the ground-truth frame of `camera` with up to `max_depth` mirror bounces.
pub fn trace_frame(world: &World, camera: &Camera, max_depth: u32) -> (Frame, TraceStats) {
    let start = Instant::now();
    let (w, h) = (camera.width, camera.height);
    let layers = max_depth as usize + 1;
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    // Tiles keep neighbouring rays together (coherent traversal); each tile is one task.
    let tiles: Vec<TileResult> = (0..tiles_x * tiles_y)
        .into_par_iter()
        .map(|tile| trace_tile(&TileJob { world, camera, max_depth, tile, tiles_x }))
        .collect();
    let mut frame = Frame {
        width: w,
        height: h,
        color: vec![Vec3::ZERO; (w * h) as usize],
        ids: vec![vec![0; (w * h) as usize]; layers],
    };
    let mut rays = 0;
    for (tile, (color, ids, r)) in tiles.into_iter().enumerate() {
        let (x0, y0, x1, y1) = tile_bounds(tile as u32, tiles_x, w, h);
        let mut k = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = (y * w + x) as usize;
                frame.color[p] = color[k];
                for l in 0..layers {
                    frame.ids[l][p] = ids[k * layers + l];
                }
                k += 1;
            }
        }
        rays += r;
    }
    let seconds = start.elapsed().as_secs_f64();
    let stats = TraceStats {
        rays,
        seconds,
        mrays_per_second: rays as f64 / seconds.max(1e-9) / 1e6,
        threads: rayon::current_num_threads(),
    };
    (frame, stats)
}

const TILE: u32 = 16;

/// The camera path through NDC point `ndc` (a pixel centre in [`trace_frame`]; the mismatch
/// classifier's rays a fraction of a pixel away use the same function): ids into `layers`.
#[inline]
pub fn trace_ndc(
    world: &World,
    camera: &Camera,
    basis: &crate::geometry::camera::CameraBasis,
    ndc: glam::Vec2,
    max_depth: u32,
    layers: &mut [u32],
) -> (Vec3, u32) {
    let ray = camera.ray_through_ndc(basis, ndc);
    // The near plane clips by view depth: t·(dir·forward) ≥ near.
    let tmin = camera.near / ray.dir.dot(basis.forward);
    trace_path(world, ray.origin, ray.dir, tmin, max_depth, layers)
}

type TileResult = (Vec<Vec3>, Vec<u32>, u64);

struct TileJob<'a> {
    world: &'a World,
    camera: &'a Camera,
    max_depth: u32,
    tile: u32,
    tiles_x: u32,
}

fn tile_bounds(tile: u32, tiles_x: u32, w: u32, h: u32) -> (u32, u32, u32, u32) {
    let (x0, y0) = ((tile % tiles_x) * TILE, (tile / tiles_x) * TILE);
    (x0, y0, (x0 + TILE).min(w), (y0 + TILE).min(h))
}

fn trace_tile(job: &TileJob) -> TileResult {
    let camera = job.camera;
    let (w, h) = (camera.width, camera.height);
    let layers = job.max_depth as usize + 1;
    let basis = camera.basis();
    let (x0, y0, x1, y1) = tile_bounds(job.tile, job.tiles_x, w, h);
    let n = ((x1 - x0) * (y1 - y0)) as usize;
    let mut color = Vec::with_capacity(n);
    let mut ids = vec![0u32; n * layers];
    let mut rays = 0u64;
    let mut k = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let ndc = crate::geometry::pixel_center_ndc(x, y, w, h);
            let (c, r) =
                trace_ndc(job.world, camera, &basis, ndc, job.max_depth, &mut ids[k * layers..(k + 1) * layers]);
            color.push(c);
            rays += r as u64;
            k += 1;
        }
    }
    (color, ids, rays)
}
