//! `mirrorvis scene --lint`: geometry that makes the two pipelines disagree for reasons that are
//! the scene's, not theirs — coplanar overlapping polygons (z-fighting: either answer is right,
//! so the classifier calls them `tie`), zero-area and non-planar polygons, geometry lying on a
//! mirror's plane (clipped from the reflection by `mirror_clip_epsilon`, z-fighting the mirror),
//! inconsistent winding across shared edges — and, as warnings, T-junctions (closed by the
//! shading mesh, `scene::t_junctions`) and unreferenced or duplicate vertices. Each finding carries the manifest fix it suggests.
//!
//! Coplanar pairs are found by bucketing polygons by their quantised plane (normal to 1e-3,
//! offset to the distance tolerance, each bucket paired with its offset neighbour), then a sweep
//! over x within a bucket: O(n log n), never all pairs (1M triangles in seconds).

use std::collections::HashMap;

use glam::{DVec2, DVec3};
use serde::Serialize;

use super::model::{vector_area, Scene};
use crate::ids::PolygonId;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LintKind {
    CoplanarOverlap,
    ZeroArea,
    NonPlanar,
    OnMirrorPlane,
    InconsistentWinding,
    TJunctions,
    UnreferencedVertices,
    DuplicateVertices,
}

crate::util::named_enum!(LintKind {
    CoplanarOverlap => "coplanar-overlap",
    ZeroArea => "zero-area",
    NonPlanar => "non-planar",
    OnMirrorPlane => "on-mirror-plane",
    InconsistentWinding => "inconsistent-winding",
    TJunctions => "t-junctions",
    UnreferencedVertices => "unreferenced-vertices",
    DuplicateVertices => "duplicate-vertices",
});

#[derive(Clone, Debug, Serialize)]
pub struct Finding {
    pub kind: LintKind,
    /// The polygons concerned (a pair for an overlap), or empty for vertex counts.
    pub polygons: Vec<u32>,
    /// Overlap area (coplanar-overlap), in scene units².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area: Option<f64>,
    pub detail: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct LintReport {
    pub scene: String,
    pub polygons: usize,
    pub findings: Vec<Finding>,
    /// Findings that make the pipelines disagree (the exit code's reason); vertex findings and
    /// winding in a `two_sided` scene are warnings.
    pub problems: usize,
    /// The manifest fix: `[geometry] hide_polygons = [...]` for one of each overlapping pair,
    /// zero-area polygons and geometry on a mirror's plane; others in words.
    pub suggested_hide_polygons: Vec<u32>,
    pub suggestions: Vec<String>,
    pub seconds: f64,
}

impl LintReport {
    pub fn count(&self, kind: LintKind) -> usize {
        self.findings.iter().filter(|f| f.kind == kind).count()
    }
}

/// Runs every check on the scene's drawn polygons.
pub fn lint(scene: &Scene) -> LintReport {
    let start = std::time::Instant::now();
    let diag = scene.bounds.diagonal() as f64;
    // Distances below this are "on the plane": ten times the mirror clip, far above f32 rounding
    // at the scene's size (1e-7 relative).
    let dist_tol = 1e-5 * diag;
    let polys: Vec<Poly> = scene.drawn_polygon_ids().map(|id| Poly::new(scene, id)).collect();
    let mut findings = Vec::new();
    let mut hide = Vec::new();
    for p in &polys {
        if p.area <= 1e-12 * diag * diag {
            findings.push(Finding {
                kind: LintKind::ZeroArea,
                polygons: vec![p.id],
                area: None,
                detail: format!("polygon {}: area {:.2e}", p.id, p.area),
            });
            hide.push(p.id);
        } else if p.off_plane > 1e-4 * p.extent {
            findings.push(Finding {
                kind: LintKind::NonPlanar,
                polygons: vec![p.id],
                area: None,
                detail: format!(
                    "polygon {}: a vertex {:.2e} off the polygon's plane (extent {:.2e})",
                    p.id, p.off_plane, p.extent
                ),
            });
        }
    }
    let overlaps = coplanar_overlaps(&polys, dist_tol);
    for &(a, b, area) in &overlaps {
        // Hide the later one unless it is a mirror's (the mirror must stay).
        let keep_b = scene.mirror_of(PolygonId(b)).is_some();
        hide.push(if keep_b { a } else { b });
        findings.push(Finding {
            kind: LintKind::CoplanarOverlap,
            polygons: vec![a, b],
            area: Some(area),
            detail: format!("polygons {a} and {b} overlap by {area:.3e} in one plane (z-fighting)"),
        });
    }
    for (m, mirror) in scene.mirrors.iter().enumerate() {
        let rect = mirror_box(scene, m, dist_tol);
        let glass: Vec<Poly> = mirror.polygon_ids.iter().map(|&id| Poly::new(scene, id)).collect();
        for p in polys.iter().filter(|p| scene.mirror_of(PolygonId(p.id)).is_none() && p.area > 0.0) {
            let on = scene
                .polygon_points(PolygonId(p.id))
                .all(|v| (mirror.plane.signed_distance_f64(v.as_dvec3())).abs() <= dist_tol);
            // Overlapping the mirror's polygons, not just touching them (a floor tile beside a
            // floor mirror is fine).
            if on
                && p.lo.cmple(rect.1).all()
                && p.hi.cmpge(rect.0).all()
                && glass.iter().map(|g| overlap_area(g, p)).sum::<f64>() > 1e-3 * p.area
            {
                hide.push(p.id);
                findings.push(Finding {
                    kind: LintKind::OnMirrorPlane,
                    polygons: vec![p.id],
                    area: None,
                    detail: format!("polygon {} lies on mirror '{}'s plane, within its bounds", p.id, mirror.name),
                });
            }
        }
    }
    // A duplicate shares every edge the same way: reported above as an overlap, not here.
    let pairs: std::collections::HashSet<(u32, u32)> = overlaps.iter().map(|&(a, b, _)| (a, b)).collect();
    let winding: Vec<(u32, u32)> =
        inconsistent_edges(scene).into_iter().filter(|&(a, b)| !pairs.contains(&(a.min(b), a.max(b)))).collect();
    let mut suggestions = Vec::new();
    if !winding.is_empty() {
        let sample: Vec<String> = winding.iter().take(4).map(|(a, b)| format!("{a}/{b}")).collect();
        findings.push(Finding {
            kind: LintKind::InconsistentWinding,
            polygons: winding.iter().take(16).flat_map(|&(a, b)| [a, b]).collect(),
            area: None,
            detail: format!(
                "{} shared edges traversed the same way by both polygons (e.g. {})",
                winding.len(),
                sample.join(", ")
            ),
        });
        if !scene.shading.two_sided {
            suggestions.push(
                "[shading] two_sided = true (the winding is not consistent), or re-orient the OBJ's faces".into(),
            );
        }
    }
    let stretches = super::t_junctions::edge_overlaps(scene);
    if !stretches.is_empty() {
        let sample: Vec<String> = stretches
            .iter()
            .take(4)
            .map(|o| format!("{}:{}/{}:{}", o.host.0, o.host_edge, o.guest.0, o.guest_edge))
            .collect();
        findings.push(Finding {
            kind: LintKind::TJunctions,
            polygons: stretches.iter().take(16).flat_map(|o| [o.host.0, o.guest.0]).collect(),
            area: None,
            detail: format!(
                "{} stretches where an edge runs along another polygon's edge without sharing its endpoints \
                 (polygon:edge, e.g. {}); the shading mesh closes each with filler triangles",
                stretches.len(),
                sample.join(", ")
            ),
        });
    }
    let (unreferenced, duplicates) = vertex_counts(scene);
    if unreferenced > 0 {
        findings.push(Finding {
            kind: LintKind::UnreferencedVertices,
            polygons: vec![],
            area: None,
            detail: format!("{unreferenced} vertices no polygon uses"),
        });
    }
    if duplicates > 0 {
        findings.push(Finding {
            kind: LintKind::DuplicateVertices,
            polygons: vec![],
            area: None,
            detail: format!("{duplicates} vertices repeat another's position exactly"),
        });
    }
    if findings.iter().any(|f| f.kind == LintKind::NonPlanar) {
        suggestions.push("triangulate the non-planar polygons in the OBJ (both pipelines fan-triangulate them, but the shading mesh subdivides them)".into());
    }
    hide.sort_unstable();
    hide.dedup();
    if !hide.is_empty() {
        suggestions.insert(0, format!("[geometry] hide_polygons = {hide:?}"));
    }
    let problems = findings
        .iter()
        .filter(|f| match f.kind {
            LintKind::UnreferencedVertices | LintKind::DuplicateVertices | LintKind::TJunctions => false,
            LintKind::InconsistentWinding => !scene.shading.two_sided,
            _ => true,
        })
        .count();
    LintReport {
        scene: scene.name.clone(),
        polygons: scene.polygon_count(),
        findings,
        problems,
        suggested_hide_polygons: hide,
        suggestions,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// One drawn polygon's plane and box, in f64.
struct Poly {
    id: u32,
    normal: DVec3,
    offset: f64,
    area: f64,
    /// Largest distance of a vertex from the Newell plane.
    off_plane: f64,
    extent: f64,
    lo: DVec3,
    hi: DVec3,
    pts: Vec<DVec3>,
}

impl Poly {
    fn new(scene: &Scene, id: PolygonId) -> Poly {
        let pts: Vec<glam::Vec3> = scene.polygon_points(id).collect();
        let va = if pts.len() >= 3 { vector_area(&pts).as_dvec3() } else { DVec3::ZERO };
        let area = va.length();
        let mut normal = va.normalize_or_zero();
        // One orientation per plane: the largest component positive (winding does not matter).
        let axis = normal.abs().max_position();
        if normal[axis] < 0.0 {
            normal = -normal;
        }
        let p: Vec<DVec3> = pts.iter().map(|v| v.as_dvec3()).collect();
        let offset = p.first().map_or(0.0, |q| normal.dot(*q));
        let off_plane = p.iter().map(|q| (normal.dot(*q) - offset).abs()).fold(0.0, f64::max);
        let lo = p.iter().copied().fold(DVec3::splat(f64::INFINITY), DVec3::min);
        let hi = p.iter().copied().fold(DVec3::splat(f64::NEG_INFINITY), DVec3::max);
        Poly { id: id.0, normal, offset, area, off_plane, extent: (hi - lo).length(), lo, hi, pts: p }
    }
}

/// Pairs of coplanar polygons whose interiors overlap: (a, b, overlap area), a < b.
fn coplanar_overlaps(polys: &[Poly], dist_tol: f64) -> Vec<(u32, u32, f64)> {
    type Key = (i64, i64, i64, i64);
    let key = |p: &Poly| -> Key {
        let q = |x: f64| (x * 1e3).round() as i64;
        (q(p.normal.x), q(p.normal.y), q(p.normal.z), (p.offset / dist_tol).floor() as i64)
    };
    let mut buckets: HashMap<Key, Vec<usize>> = HashMap::new();
    for (i, p) in polys.iter().enumerate().filter(|(_, p)| p.area > 0.0) {
        buckets.entry(key(p)).or_default().push(i);
    }
    let mut out = Vec::new();
    for (k, own) in &buckets {
        // Own bucket plus the next offset bucket (a plane straddling a boundary); pairs inside
        // the neighbour alone are its own bucket's business.
        let next = buckets.get(&(k.0, k.1, k.2, k.3 + 1));
        let mut list: Vec<(usize, bool)> = own.iter().map(|&i| (i, true)).collect();
        list.extend(next.into_iter().flatten().map(|&i| (i, false)));
        list.sort_by(|a, b| polys[a.0].lo.x.total_cmp(&polys[b.0].lo.x));
        for (n, &(i, mine)) in list.iter().enumerate() {
            let a = &polys[i];
            for &(j, theirs) in &list[n + 1..] {
                let b = &polys[j];
                if b.lo.x > a.hi.x + dist_tol {
                    break;
                }
                if !(mine || theirs) || b.lo.cmpgt(a.hi + dist_tol).any() || a.lo.cmpgt(b.hi + dist_tol).any() {
                    continue;
                }
                if a.normal.dot(b.normal) < 1.0 - 1e-6 || (a.offset - b.offset).abs() > dist_tol {
                    continue;
                }
                let area = overlap_area(a, b);
                // A thousandth of the smaller one: adjacent tiles overlap by f32 rounding only
                // (paper-hall: ~1e-6 m²); a duplicate overlaps wholly.
                if area > 1e-3 * a.area.min(b.area) {
                    out.push((a.id.min(b.id), a.id.max(b.id), area));
                }
            }
        }
    }
    out.sort_by_key(|x| (x.0, x.1));
    out
}

/// Area of the intersection of two coplanar polygons: their fan triangles clipped pairwise
/// (Sutherland–Hodgman against each triangle, convex) in `a`'s plane's 2D frame.
fn overlap_area(a: &Poly, b: &Poly) -> f64 {
    let u = a.normal.any_orthonormal_vector();
    let v = a.normal.cross(u);
    let flat = |p: &Poly| -> Vec<DVec2> { p.pts.iter().map(|q| DVec2::new(q.dot(u), q.dot(v))).collect() };
    let (pa, pb) = (flat(a), flat(b));
    let mut area = 0.0;
    for i in 1..pa.len().saturating_sub(1) {
        for j in 1..pb.len().saturating_sub(1) {
            area += tri_overlap([pa[0], pa[i], pa[i + 1]], [pb[0], pb[j], pb[j + 1]]);
        }
    }
    area
}

fn tri_overlap(t: [DVec2; 3], u: [DVec2; 3]) -> f64 {
    let mut poly: Vec<DVec2> = t.to_vec();
    let orient = (u[1] - u[0]).perp_dot(u[2] - u[0]).signum();
    for e in 0..3 {
        let (p, q) = (u[e], u[(e + 1) % 3]);
        let inside = |x: DVec2| orient * (q - p).perp_dot(x - p) >= 0.0;
        let mut next = Vec::with_capacity(poly.len() + 1);
        for k in 0..poly.len() {
            let (c, d) = (poly[k], poly[(k + 1) % poly.len()]);
            let (ic, id) = (inside(c), inside(d));
            if ic {
                next.push(c);
            }
            if ic != id {
                let (fc, fd) = ((q - p).perp_dot(c - p), (q - p).perp_dot(d - p));
                next.push(c + (d - c) * (fc / (fc - fd)));
            }
        }
        poly = next;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let mut s = 0.0;
    for k in 1..poly.len() - 1 {
        s += (poly[k] - poly[0]).perp_dot(poly[k + 1] - poly[0]);
    }
    0.5 * s.abs()
}

/// The box of mirror `m`'s polygons, grown by `pad`.
fn mirror_box(scene: &Scene, m: usize, pad: f64) -> (DVec3, DVec3) {
    let pts = scene.mirrors[m].polygon_ids.iter().flat_map(|&id| scene.polygon_points(id)).map(|v| v.as_dvec3());
    let (lo, hi) =
        pts.fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), p| (l.min(p), h.max(p)));
    (lo - pad, hi + pad)
}

/// Shared edges (vertices welded by exact position) that both of their two polygons traverse in
/// the same direction: (polygon, polygon).
fn inconsistent_edges(scene: &Scene) -> Vec<(u32, u32)> {
    let weld = welded(scene);
    let mut edges: HashMap<(u32, u32), Vec<(u32, bool)>> = HashMap::new();
    for id in scene.drawn_polygon_ids() {
        let v = scene.polygon(id);
        for k in 0..v.len() {
            let (a, b) = (weld[v[k] as usize], weld[v[(k + 1) % v.len()] as usize]);
            if a != b {
                edges.entry((a.min(b), a.max(b))).or_default().push((id.0, a < b));
            }
        }
    }
    let mut out: Vec<(u32, u32)> = edges
        .values()
        .filter(|e| e.len() == 2 && e[0].1 == e[1].1 && e[0].0 != e[1].0)
        .map(|e| (e[0].0, e[1].0))
        .collect();
    out.sort_unstable();
    out
}

/// Per vertex, the first vertex with the same position bits.
fn welded(scene: &Scene) -> Vec<u32> {
    let mut first: HashMap<[u32; 3], u32> = HashMap::with_capacity(scene.positions.len());
    scene
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| *first.entry(p.to_array().map(f32::to_bits)).or_insert(i as u32))
        .collect()
}

/// (vertices no polygon uses, vertices whose position another vertex already has).
fn vertex_counts(scene: &Scene) -> (usize, usize) {
    let mut used = vec![false; scene.positions.len()];
    for &v in &scene.polygon_vertices {
        used[v as usize] = true;
    }
    let weld = welded(scene);
    let duplicates = weld.iter().enumerate().filter(|(i, w)| **w as usize != *i).count();
    (used.iter().filter(|u| !**u).count(), duplicates)
}
