//! The mismatch classifier (docs/CONVENTIONS.md, "Mismatch classes"): for every pixel and ID
//! layer whose ids differ between a reference and a tested frame, the tracer decides why.
//!
//! - `tie`: the pixel's ray (for layer k ≥ 1 the reflected ray, rebuilt in f64 along the
//!   reference's mirrors with `Plane::reflect_dir_f64`) hits both polygons at the same distance
//!   within a relative ε — coplanar or overlapping surfaces, where either answer is right.
//! - `pvs` (only when the overlay's sets are given): the reference's polygon is missing from the
//!   set the overlay drew for that layer (direct set for layer 0, the mirror's reflected set for
//!   layer 1; deeper levels are whole-scene draws, so never).
//! - `edge`: among the tracer's paths ([`crate::tracer::trace_ndc`], the frame's own function)
//!   through points within δ pixels of the centre, one shows the tested ids up to layer k and
//!   one the reference's: the pixel centre lies within δ of an edge between them. Or outlines
//!   moved by up to δ (what vertex snapping does) would make the tested polygon the surface at
//!   the centre: it comes within δ, and everything in front of it there has its outline within
//!   δ too (`Job::snapping_explains`).
//! - `real`: everything else — a wrong surface, a leak, a wrong reflection.
//!
//! A layer that differs below the first differing layer of its pixel inherits that layer's class
//! unless it is an edge on its own: its ray follows another surface, so the first difference is
//! the cause. Why the tracer and not the 3 × 3 rule: on sub-pixel triangles the neighbours are
//! other triangles (the rule misses true edges), and a whole-pixel shift puts every reference id
//! in the neighbourhood (the rule explains a real error).

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use super::tolerance::ClassifyTolerance;
use crate::geometry::camera::{ndc_to_pixel_point_f64, pixel_point_ndc_f64};
use crate::geometry::Camera;
use crate::gpu::VisibleSet;
use crate::ids::PolygonId;
use crate::tracer::{trace_ndc, Frame};
use crate::world::World;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MismatchClass {
    Tie,
    Edge,
    Pvs,
    Real,
}

crate::util::named_enum!(MismatchClass { Tie => "tie", Edge => "edge", Pvs => "pvs", Real => "real" });

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ClassCounts {
    pub tie: usize,
    pub edge: usize,
    pub pvs: usize,
    pub real: usize,
}

impl ClassCounts {
    fn add(&mut self, c: MismatchClass) {
        *match c {
            MismatchClass::Tie => &mut self.tie,
            MismatchClass::Edge => &mut self.edge,
            MismatchClass::Pvs => &mut self.pvs,
            MismatchClass::Real => &mut self.real,
        } += 1;
    }

    pub fn total(&self) -> usize {
        self.tie + self.edge + self.pvs + self.real
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayerClasses {
    pub layer: usize,
    pub pixels: usize,
    #[serde(flatten)]
    pub counts: ClassCounts,
    /// `real / pixels`: the share of the frame, not a count.
    pub real_rate: f64,
    pub pvs_rate: f64,
}

/// One classified pixel of one layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClassifiedPixel {
    pub x: u32,
    pub y: u32,
    pub layer: usize,
    pub class: MismatchClass,
    pub reference: u32,
    pub test: u32,
}

/// The `real` pixels of one (layer, reference id, tested id), the largest groups first.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RealGroup {
    pub layer: usize,
    pub reference: u32,
    pub test: u32,
    pub pixels: usize,
    /// The first such pixel in row order, to look at.
    pub at: (u32, u32),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Classified {
    pub tolerance: ClassifyTolerance,
    pub layers: Vec<LayerClasses>,
    /// At most [`WORST_GROUPS`] groups of `real` pixels, the largest first.
    pub worst_real: Vec<RealGroup>,
    /// Every mismatched pixel and layer (for the difference images; not in the JSON).
    #[serde(skip)]
    pub pixels: Vec<ClassifiedPixel>,
}

pub const WORST_GROUPS: usize = 16;

impl Classified {
    /// Largest `real` share over the layers.
    pub fn max_real_rate(&self) -> f64 {
        self.layers.iter().map(|l| l.real_rate).fold(0.0, f64::max)
    }

    pub fn max_pvs_rate(&self) -> f64 {
        self.layers.iter().map(|l| l.pvs_rate).fold(0.0, f64::max)
    }

    /// Counts over every layer.
    pub fn totals(&self) -> ClassCounts {
        let mut t = ClassCounts::default();
        for l in &self.layers {
            t.tie += l.counts.tie;
            t.edge += l.counts.edge;
            t.pvs += l.counts.pvs;
            t.real += l.counts.real;
        }
        t
    }
}

/// Classifies every mismatch of `test` against `reference`, both frames of `camera` with up to
/// `depth` bounces. `sets` are the overlay's visible sets (enables `pvs`). Layers missing on one
/// side count as background, as in [`super::compare_frames`].
pub fn classify_mismatches(
    world: &World,
    camera: &Camera,
    depth: u32,
    reference: &Frame,
    test: &Frame,
    sets: Option<&VisibleSet>,
    tol: &ClassifyTolerance,
) -> crate::error::Result<Classified> {
    super::check_sizes(reference, test)?;
    if (camera.width, camera.height) != (reference.width, reference.height) {
        return Err(crate::error::Error::Param {
            field: "camera",
            message: format!(
                "camera is {}x{}, the frames {}x{}",
                camera.width, camera.height, reference.width, reference.height
            ),
        });
    }
    let n = (reference.width * reference.height) as usize;
    let layers = reference.ids.len().max(test.ids.len());
    let id = |f: &Frame, k: usize, i: usize| f.ids.get(k).map_or(0, |l| l[i]);
    let differing: Vec<usize> =
        (0..n).filter(|&i| (0..layers).any(|k| id(reference, k, i) != id(test, k, i))).collect();
    let job = Job { world, camera, basis: camera.basis(), depth: depth.max(layers as u32 - 1), sets, tol };
    let mut pixels: Vec<ClassifiedPixel> = differing
        .par_iter()
        .flat_map_iter(|&i| {
            let r: Vec<u32> = (0..layers).map(|k| id(reference, k, i)).collect();
            let t: Vec<u32> = (0..layers).map(|k| id(test, k, i)).collect();
            let (x, y) = ((i % reference.width as usize) as u32, (i / reference.width as usize) as u32);
            job.pixel(x, y, &r, &t)
        })
        .collect();
    pixels.sort_by_key(|p| (p.layer, p.y, p.x));
    let mut out: Vec<LayerClasses> = (0..layers)
        .map(|layer| LayerClasses { layer, pixels: n, counts: ClassCounts::default(), real_rate: 0.0, pvs_rate: 0.0 })
        .collect();
    let mut groups: std::collections::BTreeMap<(usize, u32, u32), RealGroup> = Default::default();
    for p in &pixels {
        out[p.layer].counts.add(p.class);
        if p.class == MismatchClass::Real {
            groups
                .entry((p.layer, p.reference, p.test))
                .or_insert(RealGroup {
                    layer: p.layer,
                    reference: p.reference,
                    test: p.test,
                    pixels: 0,
                    at: (p.x, p.y),
                })
                .pixels += 1;
        }
    }
    for l in &mut out {
        l.real_rate = l.counts.real as f64 / n as f64;
        l.pvs_rate = l.counts.pvs as f64 / n as f64;
    }
    let mut worst_real: Vec<RealGroup> = groups.into_values().collect();
    worst_real.sort_by(|a, b| b.pixels.cmp(&a.pixels).then((a.layer, a.at.1, a.at.0).cmp(&(b.layer, b.at.1, b.at.0))));
    worst_real.truncate(WORST_GROUPS);
    Ok(Classified { tolerance: *tol, layers: out, worst_real, pixels })
}

struct Job<'a> {
    world: &'a World,
    camera: &'a Camera,
    basis: crate::geometry::camera::CameraBasis,
    depth: u32,
    sets: Option<&'a VisibleSet>,
    tol: &'a ClassifyTolerance,
}

/// Directions of the rays around the pixel centre, at radius δ and δ/2 (eight each): an edge
/// within 0.92·δ of the centre is crossed by one of the outer ring, a sliver narrower than δ
/// by the inner one.
const RING: usize = 8;

/// How many surfaces in front of a tested polygon [`Job::snapping_explains`] looks at before it
/// gives up (calls the pixel real): a stack of slivers deeper than this is no snapping artefact.
const MAX_SURFACES_IN_FRONT: usize = 16;

impl Job<'_> {
    fn pixel(&self, x: u32, y: u32, r: &[u32], t: &[u32]) -> Vec<ClassifiedPixel> {
        let paths = self.nearby_paths(x, y);
        let first = (0..r.len()).find(|&k| r[k] != t[k]).expect("a differing pixel");
        let first_class = self.classify_first(x, y, first, r, t, &paths);
        (first..r.len())
            .filter(|&k| r[k] != t[k])
            .map(|k| {
                let class =
                    if k == first || !self.edge(x, y, &paths, r, t, k) { first_class } else { MismatchClass::Edge };
                ClassifiedPixel { x, y, layer: k, class, reference: r[k], test: t[k] }
            })
            .collect()
    }

    fn classify_first(&self, x: u32, y: u32, k: usize, r: &[u32], t: &[u32], paths: &[Vec<u32>]) -> MismatchClass {
        if let Some(ray) = self.reference_ray(x, y, k, r) {
            if let (Some(ta), Some(tb)) = (ray.hit(self.world, r[k]), ray.hit(self.world, t[k])) {
                if (ta - tb).abs() <= self.tol.tie_epsilon * ta.max(tb) {
                    return MismatchClass::Tie;
                }
            }
        }
        if self.missing_from_sets(k, r) {
            return MismatchClass::Pvs;
        }
        if self.edge(x, y, paths, r, t, k) {
            return MismatchClass::Edge;
        }
        MismatchClass::Real
    }

    /// Is pixel (x, y)'s layer `k` an edge: do the rays within δ show the reference's ids, and
    /// the tested ids — among the rings, or by [`Job::snapping_explains`]?
    fn edge(&self, x: u32, y: u32, paths: &[Vec<u32>], r: &[u32], t: &[u32], k: usize) -> bool {
        shows(paths, r, k) && (shows(paths, t, k) || self.snapping_explains(x, y, k, t))
    }

    /// Would moving polygon outlines by up to δ let the tested polygon `t[k]` (seen along the
    /// mirrors `t[..k]`) be the surface at the pixel centre? The rasteriser snaps each vertex to
    /// its sub-pixel grid on its own, so every outline within δ of the centre may fall on either
    /// side of it: the tested polygon must come within δ of the centre, and every surface the
    /// centre's ray meets in front of it must have its outline within δ too. The rings miss both
    /// cases this finds: a face that is in front only along a line (it meets its neighbour at a
    /// shared silhouette or fold edge, and ties with it exactly there), and a polygon behind a
    /// sliver narrower than δ that snapping removed.
    fn snapping_explains(&self, x: u32, y: u32, k: usize, t: &[u32]) -> bool {
        let scene = &self.world.scene;
        let id = t[k];
        if id == 0 || id as usize > scene.polygon_count() || scene.polygon_hidden[PolygonId(id).index()] {
            return false;
        }
        let centre = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
        let Some(outline) = self.outline_distance(centre, &t[..k]) else { return false };
        let ndc_of = |p: DVec2| pixel_point_ndc_f64(p, self.camera.width, self.camera.height);
        let Some(ray) = self.ray_along(ndc_of(centre), &t[..k]) else { return false };
        // The tested polygon's depth at the centre: where the centre's ray hits it, else where
        // it meets its plane — what a rasteriser interpolates there once snapping has moved the
        // outline across the centre (at grazing angles the depth at the outline's nearest point
        // is far off). Only when the ray runs along the plane, the nearest point's.
        let distance = ray.hit(self.world, id).or_else(|| {
            let (gap, nearest) = outline(id);
            if gap > self.tol.edge_delta_px {
                return None;
            }
            ray.plane_distance(self.world, id).or_else(|| self.ray_along(ndc_of(nearest), &t[..k])?.hit(self.world, id))
        });
        let Some(distance) = distance else { return false };
        // Every surface in front along the centre's ray (the tracer's f32 BVH, from the nearest
        // on), beyond a tie, must be uncertain at the centre too.
        let (origin, dir) = (ray.origin.as_vec3(), ray.dir.as_vec3());
        let skip = ray.skip.map_or(crate::scene::NO_MIRROR, |m| m as u32);
        let limit = (distance * (1.0 - self.tol.tie_epsilon)) as f32;
        let mut tmin = ray.tmin as f32;
        for _ in 0..MAX_SURFACES_IN_FRONT {
            let Some(hit) = self.world.bvh.closest_hit(origin, dir, tmin, limit, skip) else { return true };
            if hit.polygon.0 != id && outline(hit.polygon.0).0 > self.tol.edge_delta_px {
                return false;
            }
            // The next float after the hit (t ≥ 0; `f32::next_up` is newer than the MSRV).
            tmin = f32::from_bits(hit.t.max(0.0).to_bits() + 1);
        }
        false
    }

    /// For the mirrors of the polygons in `chain`: a function giving, for a polygon, the
    /// distance in pixels from `centre` (film pixels) to its outline as the camera sees it
    /// through them (mirrored, projected; sides reaching behind the eye are left out), and the
    /// outline's nearest point. None where `chain` holds a polygon that is no mirror.
    fn outline_distance(&self, centre: DVec2, chain: &[u32]) -> Option<impl Fn(u32) -> (f64, DVec2) + '_> {
        let scene = &self.world.scene;
        let mut to_virtual = glam::DMat4::IDENTITY;
        for &m in chain {
            let mirror = (m != 0).then(|| scene.mirror_of(PolygonId(m))).flatten()?;
            to_virtual *= scene.mirrors[mirror].plane.reflection_matrix_f64();
        }
        let (w, h) = (self.camera.width, self.camera.height);
        let clip_from_world = self.camera.view_projection_f64() * to_virtual;
        Some(move |id: u32| {
            let screen: Vec<Option<DVec2>> = scene
                .polygon_points(PolygonId(id))
                .map(|p| {
                    let c = clip_from_world * p.as_dvec3().extend(1.0);
                    (c.w > 0.0).then(|| ndc_to_pixel_point_f64(DVec2::new(c.x, c.y) / c.w, w, h))
                })
                .collect();
            let mut best = (f64::INFINITY, centre);
            for i in 0..screen.len() {
                let (Some(a), Some(b)) = (screen[i], screen[(i + 1) % screen.len()]) else { continue };
                let d = b - a;
                let s = if d.length_squared() > 0.0 {
                    ((centre - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let nearest = a + d * s;
                if nearest.distance(centre) < best.0 {
                    best = (nearest.distance(centre), nearest);
                }
            }
            best
        })
    }

    /// Is the reference's polygon of layer `k` absent from the set the overlay drew there?
    fn missing_from_sets(&self, k: usize, r: &[u32]) -> bool {
        let Some(sets) = self.sets else { return false };
        if r[k] == 0 {
            return false;
        }
        let id = PolygonId(r[k]);
        let clusters = self.world.scene.clusters();
        match k {
            0 => !sets.holds(None, id, clusters),
            1 => match self.world.scene.mirror_of(PolygonId(r[0])).filter(|_| r[0] != 0) {
                Some(m) => !sets.holds(Some(m), id, clusters),
                None => false,
            },
            _ => false,
        }
    }

    /// The tracer's id layers for the pixel centre and the two rings around it.
    fn nearby_paths(&self, x: u32, y: u32) -> Vec<Vec<u32>> {
        let delta = self.tol.edge_delta_px;
        let mut offsets = vec![(0.0, 0.0)];
        for radius in [delta, 0.5 * delta] {
            for j in 0..RING {
                let a = std::f64::consts::TAU * j as f64 / RING as f64;
                offsets.push((radius * a.cos(), radius * a.sin()));
            }
        }
        offsets
            .into_iter()
            .map(|(dx, dy)| {
                let point = DVec2::new(x as f64 + 0.5 + dx, y as f64 + 0.5 + dy);
                let ndc = pixel_point_ndc_f64(point, self.camera.width, self.camera.height).as_vec2();
                let mut layers = vec![0; self.depth as usize + 1];
                trace_ndc(self.world, self.camera, &self.basis, ndc, self.depth, &mut layers);
                layers
            })
            .collect()
    }

    /// The ray of layer `k` of pixel (x, y) in f64, bounced off the reference's mirrors (None
    /// where the reference's path does not reach layer k by a front-side mirror hit).
    fn reference_ray(&self, x: u32, y: u32, k: usize, r: &[u32]) -> Option<RayF64> {
        let centre = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
        self.ray_along(pixel_point_ndc_f64(centre, self.camera.width, self.camera.height), &r[..k])
    }

    /// The ray through `ndc` in f64, bounced off the mirrors of the polygons in `chain` (None
    /// where one is not a mirror polygon or the ray meets its plane from behind).
    fn ray_along(&self, ndc: DVec2, chain: &[u32]) -> Option<RayF64> {
        let scene = &self.world.scene;
        let (mut origin, mut dir) = self.camera.ray_through_ndc_f64(ndc);
        let forward = (self.camera.target.as_dvec3() - origin).normalize();
        let mut ray = RayF64 { origin, dir, tmin: self.camera.near as f64 / dir.dot(forward), skip: None };
        for &id in chain {
            let m = (id != 0).then(|| scene.mirror_of(PolygonId(id))).flatten()?;
            let plane = &scene.mirrors[m].plane;
            let n = plane.normal.as_dvec3();
            let towards = dir.dot(n);
            if towards >= 0.0 {
                return None;
            }
            origin += dir * (-plane.signed_distance_f64(origin) / towards);
            dir = plane.reflect_dir_f64(dir);
            // The tracer's clip: only what lies beyond the plane by mirror_clip_epsilon.
            let eps = scene.mirror_clip_epsilon() as f64;
            let tmin = ((eps - plane.signed_distance_f64(origin)) / dir.dot(n)).max(0.0);
            ray = RayF64 { origin, dir, tmin, skip: Some(m) };
        }
        Some(ray)
    }
}

/// Does one of the paths show the ids `want` up to layer `k`?
fn shows(paths: &[Vec<u32>], want: &[u32], k: usize) -> bool {
    paths.iter().any(|p| (0..=k).all(|j| p.get(j).copied().unwrap_or(0) == want[j]))
}

struct RayF64 {
    origin: DVec3,
    dir: DVec3,
    tmin: f64,
    skip: Option<usize>,
}

impl RayF64 {
    /// Where the ray meets the plane of polygon `id` (that of its first fan triangle: the
    /// scenes' polygons are planar to within their planarity tolerance), if at t ≥ tmin and not
    /// within 1e-9 of running along it.
    fn plane_distance(&self, world: &World, id: u32) -> Option<f64> {
        let p: Vec<DVec3> = world.scene.polygon_points(PolygonId(id)).take(3).map(|v| v.as_dvec3()).collect();
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let towards = self.dir.dot(n);
        if towards.abs() < 1e-9 {
            return None;
        }
        let t = (p[0] - self.origin).dot(n) / towards;
        (t >= self.tmin).then_some(t)
    }

    /// Nearest t ≥ tmin at which the ray meets polygon `id` (its fan triangles, Möller–Trumbore
    /// in f64 with the tracer's barycentric slack); None for the background, hidden polygons
    /// and the mirror the ray left.
    fn hit(&self, world: &World, id: u32) -> Option<f64> {
        let scene = &world.scene;
        if id == 0 || id as usize > scene.polygon_count() {
            return None;
        }
        let pid = PolygonId(id);
        if scene.polygon_hidden[pid.index()] || (self.skip.is_some() && scene.mirror_of(pid) == self.skip) {
            return None;
        }
        let p: Vec<DVec3> = scene.polygon_points(pid).map(|v| v.as_dvec3()).collect();
        let slack = crate::bvh::EDGE_SLACK as f64;
        let mut best: Option<f64> = None;
        for j in 1..p.len().saturating_sub(1) {
            let (e1, e2) = (p[j] - p[0], p[j + 1] - p[0]);
            let pv = self.dir.cross(e2);
            let det = e1.dot(pv);
            if det == 0.0 {
                continue;
            }
            let s = self.origin - p[0];
            let u = s.dot(pv) / det;
            let q = s.cross(e1);
            let v = self.dir.dot(q) / det;
            if u < -slack || v < -slack || u + v > 1.0 + slack {
                continue;
            }
            let t = e2.dot(q) / det;
            if t >= self.tmin && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(layer: usize, pixels: usize, counts: ClassCounts) -> LayerClasses {
        LayerClasses {
            layer,
            pixels,
            counts,
            real_rate: counts.real as f64 / pixels as f64,
            pvs_rate: counts.pvs as f64 / pixels as f64,
        }
    }

    #[test]
    fn counts_totals_and_the_largest_rates_over_layers() {
        let mut a = ClassCounts::default();
        for c in [MismatchClass::Tie, MismatchClass::Edge, MismatchClass::Edge, MismatchClass::Pvs, MismatchClass::Real]
        {
            a.add(c);
        }
        assert_eq!(a, ClassCounts { tie: 1, edge: 2, pvs: 1, real: 1 });
        assert_eq!(a.total(), 5);
        let b = ClassCounts { tie: 0, edge: 1, pvs: 6, real: 3 };
        let c = Classified {
            tolerance: ClassifyTolerance::default(),
            layers: vec![layer(0, 100, a), layer(1, 100, b)],
            worst_real: Vec::new(),
            pixels: Vec::new(),
        };
        assert_eq!(c.totals(), ClassCounts { tie: 1, edge: 3, pvs: 7, real: 4 });
        // The largest share, whichever layer holds it (layer 1 for both here, layer 0 below).
        assert_eq!(c.max_real_rate(), 0.03);
        assert_eq!(c.max_pvs_rate(), 0.06);
        let c = Classified { layers: vec![layer(0, 10, b), layer(1, 10, a)], ..c };
        assert_eq!((c.max_real_rate(), c.max_pvs_rate()), (0.3, 0.6));
    }

    fn edge(paths: &[Vec<u32>], r: &[u32], t: &[u32], k: usize) -> bool {
        shows(paths, r, k) && shows(paths, t, k)
    }

    #[test]
    fn an_edge_needs_both_id_paths_up_to_the_layer_among_the_nearby_rays() {
        let paths = vec![vec![1, 5, 0], vec![2, 6, 0], vec![1, 7, 0]];
        // Layer 0: 1 and 2 are both seen nearby.
        assert!(edge(&paths, &[1, 5, 0], &[2, 6, 0], 0));
        // Layer 1: (1, 5) and (1, 7) are both seen; (1, 6) is not.
        assert!(edge(&paths, &[1, 5, 0], &[1, 7, 0], 1));
        assert!(!edge(&paths, &[1, 5, 0], &[1, 6, 0], 1));
        // Only one side seen: not an edge, whichever side it is.
        assert!(!edge(&paths, &[3, 0, 0], &[1, 5, 0], 0));
        assert!(!edge(&paths, &[1, 5, 0], &[3, 0, 0], 0));
        // A missing layer of a short path reads as background.
        assert!(edge(&[vec![4], vec![1, 5]], &[4, 0], &[1, 5], 1));
    }
}
