//! From-region visibility by ray sampling: which polygons are seen first along random rays from
//! a region of origins through a target rectangle (optionally only beyond a mirror plane).
//! The reference the baked PVS sets are measured against.

use std::collections::BTreeMap;

use glam::Vec3;
use rayon::prelude::*;

use crate::geometry::{Aabb, Plane, Rect3};
use crate::ids::PolygonId;
use crate::scene::NO_MIRROR;
use crate::util::Rng;
use crate::world::World;

#[derive(Clone, Copy, Debug)]
pub enum Region {
    Box(Aabb),
    Rect(Rect3),
}

impl Region {
    fn sample(&self, rng: &mut Rng) -> Vec3 {
        match self {
            Region::Box(b) => Vec3::new(
                rng.range_f32(b.min.x, b.max.x),
                rng.range_f32(b.min.y, b.max.y),
                rng.range_f32(b.min.z, b.max.z),
            ),
            Region::Rect(r) => r.point_at(rng.next_f32(), rng.next_f32()),
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct RegionQuery {
    pub origins: Region,
    pub target: Rect3,
    pub rays: u32,
    pub seed: u64,
    /// Count only hits beyond this plane (on its front side), ignoring this mirror's polygons:
    /// for reflected beams, which start behind a mirror and pass through it.
    pub beyond: Option<(Plane, u32)>,
    /// Start rays only from free space ([`super::solid::inside_solid`] origins are redrawn):
    /// what the bake's eye points do.
    pub free_origins: bool,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct RegionVisibility {
    /// Rays whose first hit was each polygon.
    pub hits: BTreeMap<PolygonId, u32>,
    /// Rays that hit nothing (or missed the clip plane).
    pub misses: u32,
    pub rays: u32,
}

/// Where a ray of a reflected beam starts to count: beyond `plane` (crossed from its back side)
/// by the tracer's (and rasteriser's) clip epsilon, so what lies on the mirror's own plane is
/// not seen in it; None where the ray does not cross the plane from behind. The sampled PVS
/// (`bake::lines`) and its reference here use this one rule.
pub fn beyond_plane_tmin(world: &World, plane: &Plane, o: Vec3, dir: Vec3) -> Option<f32> {
    match plane.intersect_ray(o, dir) {
        Some(t) if t >= 0.0 && dir.dot(plane.normal) > 0.0 => {
            Some(t.max(super::frame::beyond_mirror_tmin(world, plane, o, dir)))
        }
        _ => None,
    }
}

/// Shoots `rays` seeded random rays and returns the first-hit polygons with their ray counts.
/// Deterministic for a given query, whatever the thread count.
pub fn visible_from_region(world: &World, q: &RegionQuery) -> RegionVisibility {
    const CHUNK: u32 = 1024;
    let chunks = q.rays.div_ceil(CHUNK);
    let partial: Vec<(BTreeMap<PolygonId, u32>, u32)> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut rng = Rng::for_stream(q.seed, c as u64);
            let mut hits = BTreeMap::new();
            let mut misses = 0;
            let n = CHUNK.min(q.rays - c * CHUNK);
            for _ in 0..n {
                let mut o = q.origins.sample(&mut rng);
                // Redraw origins inside solid geometry (bounded: a cell of solid stays as it is).
                if q.free_origins {
                    for _ in 0..16 {
                        if !super::solid::inside_solid(world, o) {
                            break;
                        }
                        o = q.origins.sample(&mut rng);
                    }
                }
                let target = q.target.point_at(rng.next_f32(), rng.next_f32());
                let d = target - o;
                let len = d.length();
                if len <= 0.0 {
                    misses += 1;
                    continue;
                }
                let dir = d / len;
                let (tmin, skip) = match q.beyond {
                    Some((plane, mirror)) => match beyond_plane_tmin(world, &plane, o, dir) {
                        Some(t) => (t, mirror),
                        None => {
                            misses += 1;
                            continue;
                        }
                    },
                    None => (0.0, NO_MIRROR),
                };
                match world.bvh.closest_hit(o, dir, tmin, f32::INFINITY, skip) {
                    Some(h) => *hits.entry(h.polygon).or_insert(0) += 1,
                    None => misses += 1,
                }
            }
            (hits, misses)
        })
        .collect();
    let mut out = RegionVisibility { rays: q.rays, ..Default::default() };
    for (hits, misses) in partial {
        out.misses += misses;
        for (k, v) in hits {
            *out.hits.entry(k).or_insert(0) += v;
        }
    }
    out
}
