//! The ray-casting core: an obvhs BVH over the scene's own polygons, fan-triangulated (not the
//! finer shading mesh, which only interpolates the diffuse component), closest hit (polygon id,
//! fan triangle, distance, barycentrics) and occlusion queries. Used by the diffuse precompute
//! (shadow rays), the tracer and the ray ID source; knows nothing of cameras, frames or the GPU.
//!
//! Robustness (docs/PLATFORM.md): obvhs' CWBVH raises the box entry distance to 1e-4, so a hit
//! nearer than that to the origin can be missed. BVH2 has no such gap. For CWBVH every query is
//! started [`CWBVH_PULLBACK`] behind its origin and the interval shifted by as much, which
//! restores the near hits in exact arithmetic; hits behind the true origin are excluded by the
//! shifted `tmin`.

use std::time::{Duration, Instant};

use glam::{Vec2, Vec3, Vec3A};
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use serde::{Deserialize, Serialize};

use crate::ids::PolygonId;
use crate::scene::{Scene, NO_MIRROR};

/// Distance a CWBVH query starts behind its origin (twice obvhs' 1e-4 box epsilon).
pub const CWBVH_PULLBACK: f32 = 2e-4;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BvhKind {
    /// Binary BVH (PLOC + reinsertion), no near-hit gap. The default: as fast as CWBVH on this
    /// machine's coherent rays (see benches/README.md).
    #[default]
    Bvh2,
    /// Compressed wide BVH8 (SIMD traversal).
    Cwbvh,
}

crate::util::named_enum!(BvhKind { Bvh2 => "bvh2", Cwbvh => "cwbvh" });

enum Tree {
    Bvh2(Bvh2),
    Cwbvh(CwBvh),
}

/// A closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    /// Index into [`Scene::triangles`].
    pub triangle: u32,
    pub polygon: PolygonId,
    /// Which fan triangle of the polygon: (p0, p_{fan+1}, p_{fan+2}).
    pub fan: u32,
    /// BVH primitive slot, for [`SceneBvh::barycentrics`] (computed only where shading needs
    /// it, not on every id-only query of the bake and the region sampler).
    slot: u32,
}

pub struct SceneBvh {
    kind: BvhKind,
    tree: Tree,
    /// Triangles in BVH primitive order (so leaves index them directly), with edges and normal
    /// precomputed for intersection.
    pre: Vec<PreTriangle>,
    /// BVH primitive slot → index into `Scene::triangles`.
    slot_triangle: Vec<u32>,
    /// BVH primitive slot → fan index within its polygon.
    slot_fan: Vec<u32>,
    /// BVH primitive slot → polygon id.
    slot_polygon: Vec<u32>,
    /// BVH primitive slot → mirror index or NO_MIRROR.
    slot_mirror: Vec<u32>,
    pub build_time: Duration,
}

impl SceneBvh {
    /// Builds over the scene's own polygons (fan-triangulated), not the finer shading mesh:
    /// the same geometry, several times fewer triangles (staircase2: 31k instead of 155k).
    pub fn build(scene: &Scene, kind: BvhKind) -> SceneBvh {
        let start = Instant::now();
        let scene_tris = scene.triangles();
        let mut fan_of = Vec::with_capacity(scene_tris.len());
        let mut last = PolygonId(0);
        let mut k = 0;
        for (_, id) in &scene_tris {
            if *id != last {
                last = *id;
                k = 0;
            }
            fan_of.push(k);
            k += 1;
        }
        let p = |v: u32| Vec3A::from(scene.positions[v as usize]);
        let tris: Vec<Triangle> =
            scene_tris.iter().map(|([a, b, c], _)| Triangle { v0: p(*a), v1: p(*b), v2: p(*c) }).collect();
        let mut core = Duration::default();
        // The highest-quality preset: much faster traversal than `medium_build` on paper-hall
        // for a build that stays well under a second here (benches/README.md says how measured).
        let params = BvhBuildParams::very_slow_build();
        let (tree, indices) = match kind {
            BvhKind::Bvh2 => {
                let b = obvhs::bvh2::builder::build_bvh2_from_tris(&tris, params, &mut core);
                let idx = b.primitive_indices.clone();
                (Tree::Bvh2(b), idx)
            }
            BvhKind::Cwbvh => {
                let b = obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, params, &mut core);
                let idx = b.primitive_indices.clone();
                (Tree::Cwbvh(b), idx)
            }
        };
        let pre = indices.iter().map(|&i| PreTriangle::new(&tris[i as usize])).collect();
        let slot_polygon: Vec<u32> = indices.iter().map(|&i| scene_tris[i as usize].1 .0).collect();
        let slot_fan = indices.iter().map(|&i| fan_of[i as usize]).collect();
        let slot_mirror = slot_polygon.iter().map(|&p| scene.polygon_mirror[(p - 1) as usize]).collect();
        SceneBvh {
            kind,
            tree,
            pre,
            slot_triangle: indices,
            slot_fan,
            slot_polygon,
            slot_mirror,
            build_time: start.elapsed(),
        }
    }

    pub fn kind(&self) -> BvhKind {
        self.kind
    }

    pub fn triangle_count(&self) -> usize {
        self.pre.len()
    }

    /// Closest hit along `origin + t·dir` for t ∈ [tmin, tmax], ignoring the polygons of mirror
    /// `skip_mirror` (pass [`NO_MIRROR`] to skip nothing). `dir` need not be unit length; t is in
    /// its units.
    #[inline(always)]
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32, skip_mirror: u32) -> Option<Hit> {
        let (o, shift) = self.query_origin(origin, dir);
        let ray = Ray::new(o, dir.into(), tmin + shift, tmax + shift);
        let mut hit = RayHit::none();
        let found = match &self.tree {
            Tree::Bvh2(b) => b.ray_traverse(ray, &mut hit, |r, slot| self.intersect(r, slot, skip_mirror)),
            Tree::Cwbvh(b) => b.ray_traverse(ray, &mut hit, |r, slot| self.intersect(r, slot, skip_mirror)),
        };
        if !found {
            return None;
        }
        Some(self.hit(hit.primitive_id as usize, hit.t - shift))
    }

    /// Is anything other than polygon `skip` hit for t ∈ [tmin, tmax]?
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32, skip: PolygonId) -> bool {
        if tmax <= tmin {
            return false;
        }
        let (o, shift) = self.query_origin(origin, dir);
        let ray = Ray::new(o, dir.into(), tmin + shift, tmax + shift);
        let f = |r: &Ray, slot: usize| {
            if self.slot_polygon[slot] == skip.0 {
                f32::INFINITY
            } else {
                self.pre[slot].intersect(r)
            }
        };
        let miss = match &self.tree {
            Tree::Bvh2(b) => b.ray_traverse_miss(ray, f),
            Tree::Cwbvh(b) => b.ray_traverse_miss(ray, f),
        };
        !miss
    }

    #[inline(always)]
    fn query_origin(&self, origin: Vec3, dir: Vec3) -> (Vec3A, f32) {
        match self.kind {
            BvhKind::Bvh2 => (origin.into(), 0.0),
            BvhKind::Cwbvh => {
                let len = dir.length();
                let shift = CWBVH_PULLBACK / len;
                ((origin - dir * shift).into(), shift)
            }
        }
    }

    #[inline(always)]
    fn intersect(&self, ray: &Ray, slot: usize, skip_mirror: u32) -> f32 {
        if skip_mirror != NO_MIRROR && self.slot_mirror[slot] == skip_mirror {
            return f32::INFINITY;
        }
        self.pre[slot].intersect(ray)
    }

    /// Brute force over every triangle: the reference the BVH is tested against.
    pub fn closest_hit_brute_force(
        &self,
        origin: Vec3,
        dir: Vec3,
        tmin: f32,
        tmax: f32,
        skip_mirror: u32,
    ) -> Option<Hit> {
        let ray = Ray::new(origin.into(), dir.into(), tmin, tmax);
        let mut best: Option<(f32, usize)> = None;
        for slot in 0..self.pre.len() {
            let t = self.intersect(&ray, slot, skip_mirror);
            if t.is_finite() && best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, slot));
            }
        }
        best.map(|(t, slot)| self.hit(slot, t))
    }

    fn hit(&self, slot: usize, t: f32) -> Hit {
        Hit {
            t,
            triangle: self.slot_triangle[slot],
            polygon: PolygonId(self.slot_polygon[slot]),
            fan: self.slot_fan[slot],
            slot: slot as u32,
        }
    }

    /// Barycentrics (b1, b2) of `point` (on the hit's triangle) within the hit's fan triangle
    /// (p0, p_{fan+1}, p_{fan+2}): point = (1 − b1 − b2)·p0 + b1·p_{fan+1} + b2·p_{fan+2}.
    /// Signed sub-triangle areas over the whole: stable for slivers.
    pub fn barycentrics(&self, hit: &Hit, point: Vec3) -> Vec2 {
        let tri = &self.pre[hit.slot as usize];
        // PreTriangle keeps e1 = v0 − v1 and e2 = v2 − v0; here the edges from v0.
        let (ea, eb) = (-tri.e1, tri.e2);
        let n = -tri.n;
        let nn = n.length_squared();
        if nn < f32::MIN_POSITIVE {
            return Vec2::ZERO;
        }
        let d = Vec3A::from(point) - tri.v0;
        let b1 = d.cross(eb).dot(n) / nn;
        let b2 = ea.cross(d).dot(n) / nn;
        Vec2::new(b1, b2).clamp(Vec2::ZERO, Vec2::ONE)
    }
}

/// Barycentric slack of the triangle test: edges are widened by this share of the triangle so
/// that a ray through an edge shared by two triangles hits at least one of them (plain
/// Möller–Trumbore can miss both through rounding: a "leak").
pub const EDGE_SLACK: f32 = 1e-6;

/// A triangle prepared for intersection: `v0`, the edges `v0 − v1`, `v2 − v0` and their cross
/// product (what Möller–Trumbore would otherwise recompute per test).
#[derive(Clone, Copy, Debug)]
struct PreTriangle {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    n: Vec3A,
}

impl PreTriangle {
    fn new(t: &Triangle) -> Self {
        let e1 = t.v0 - t.v1;
        let e2 = t.v2 - t.v0;
        PreTriangle { v0: t.v0, e1, e2, n: e1.cross(e2) }
    }

    /// Möller–Trumbore with edges widened by [`EDGE_SLACK`]; t in [tmin, tmax] or infinity.
    #[inline(always)]
    fn intersect(&self, ray: &Ray) -> f32 {
        let c = self.v0 - ray.origin;
        let r = ray.direction.cross(c);
        let det = self.n.dot(ray.direction);
        if det == 0.0 {
            return f32::INFINITY;
        }
        let inv_det = 1.0 / det;
        let u = r.dot(self.e2) * inv_det;
        let v = r.dot(self.e1) * inv_det;
        let w = 1.0 - u - v;
        if u >= -EDGE_SLACK && v >= -EDGE_SLACK && w >= -EDGE_SLACK {
            let t = self.n.dot(c) * inv_det;
            if t >= ray.tmin && t <= ray.tmax {
                return t;
            }
        }
        f32::INFINITY
    }
}
