//! T-junctions of the source mesh: stretches where one polygon's edge runs along another's
//! without the two sharing their endpoints (a vertex of one lies inside the other's edge).
//! Geometrically the surfaces meet; rasterised, the two sides of the stretch carry different
//! vertices, and vertex snapping opens a crack between them that shows the background for a
//! pixel here and there (the shading mesh fills each stretch: `diffuse::mesh`).
//!
//! Found without comparing all pairs: the drawn polygons' distinct vertices go into a uniform
//! grid, each edge visits the cells along itself, and every vertex strictly inside an edge
//! (within [`T_JUNCTION_TOLERANCE`] of it) is checked for an edge of its own polygon that runs
//! along the host edge. O(edges × cells an edge crosses), a million triangles in about a second.

use std::collections::HashMap;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::model::Scene;
use crate::ids::PolygonId;

/// A vertex is on an edge within this share of the scene's diagonal: about ten f32 ulps at the
/// scene's size, the rounding of a vertex written in decimal by a modelling tool.
pub const T_JUNCTION_TOLERANCE: f64 = 1e-6;

/// Grid cells per axis at most (a guard for scenes of a few huge edges and a dense corner).
const MAX_CELLS_PER_AXIS: f64 = 2048.0;

/// Grid slabs the edges walk, on average per edge, at most.
const SLABS_PER_EDGE: f64 = 8.0;

/// Edge `guest_edge` of polygon `guest` runs along edge `host_edge` of polygon `host` over a
/// stretch of positive length, and one of the guest edge's endpoints lies strictly inside the
/// host edge. Edge k of a polygon goes from its point k to point k + 1 (cyclically).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct EdgeOverlap {
    pub host: PolygonId,
    pub host_edge: u32,
    pub guest: PolygonId,
    pub guest_edge: u32,
}

/// Edge k of `id`: its points k and k + 1.
pub fn polygon_edge(scene: &Scene, id: PolygonId, k: u32) -> (Vec3, Vec3) {
    let v = scene.polygon(id);
    let k = k as usize;
    (scene.positions[v[k] as usize], scene.positions[v[(k + 1) % v.len()] as usize])
}

/// Every T-junction stretch between the scene's drawn polygons, sorted.
pub fn edge_overlaps(scene: &Scene) -> Vec<EdgeOverlap> {
    let tol = T_JUNCTION_TOLERANCE * f64::from(scene.bounds.diagonal()).max(f64::MIN_POSITIVE);
    let topology = Topology::of(scene);
    if topology.edges.is_empty() {
        return Vec::new();
    }
    let grid = VertexGrid::new(&topology, tol);
    let mut out: Vec<EdgeOverlap> = topology
        .edges
        .par_iter()
        .flat_map_iter(|host| {
            let mut found = Vec::new();
            let (a, b) = (host.a.as_dvec3(), host.b.as_dvec3());
            let d = b - a;
            let (len2, len) = (d.length_squared(), d.length());
            grid.near_segment(a, b, tol, |v| {
                let p = topology.vertices[v as usize].as_dvec3();
                let t = (p - a).dot(d) / len2;
                let off = (p - (a + d * t)).length();
                // Strictly inside: farther than the tolerance from both endpoints.
                if off > tol || t * len <= tol || (1.0 - t) * len <= tol {
                    return;
                }
                for guest in topology.incident(v) {
                    if guest.polygon == host.polygon {
                        continue;
                    }
                    let (c, w) = (guest.a.as_dvec3(), guest.b.as_dvec3());
                    let other = if guest.a_vertex == v { w } else { c };
                    let tw = (other - a).dot(d) / len2;
                    if (other - (a + d * tw)).length() > tol {
                        continue;
                    }
                    // The shared stretch: [t, tw] ∩ [0, 1], of positive length.
                    let (lo, hi) = (t.min(tw).max(0.0), t.max(tw).min(1.0));
                    if (hi - lo) * len > tol {
                        found.push(EdgeOverlap {
                            host: host.polygon,
                            host_edge: host.edge,
                            guest: guest.polygon,
                            guest_edge: guest.edge,
                        });
                    }
                }
            });
            found
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// One polygon edge with its endpoints' distinct-vertex ids.
struct EdgeRecord {
    polygon: PolygonId,
    edge: u32,
    a: Vec3,
    b: Vec3,
    a_vertex: u32,
    b_vertex: u32,
}

/// The drawn polygons' edges over their distinct vertex positions.
struct Topology {
    vertices: Vec<Vec3>,
    edges: Vec<EdgeRecord>,
    /// Edges at each vertex: `incident[offsets[v]..offsets[v + 1]]`, indices into `edges`.
    offsets: Vec<u32>,
    incident: Vec<u32>,
}

impl Topology {
    fn of(scene: &Scene) -> Topology {
        let key = |v: Vec3| (v + Vec3::ZERO).to_array().map(f32::to_bits);
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        let mut vertices = Vec::new();
        let mut edges = Vec::new();
        for id in scene.drawn_polygon_ids() {
            let v = scene.polygon(id);
            for k in 0..v.len() {
                let (a, b) = (scene.positions[v[k] as usize], scene.positions[v[(k + 1) % v.len()] as usize]);
                if key(a) == key(b) || !a.is_finite() || !b.is_finite() {
                    continue;
                }
                let mut id_of = |p: Vec3| {
                    *index.entry(key(p)).or_insert_with(|| {
                        vertices.push(p);
                        vertices.len() as u32 - 1
                    })
                };
                let (a_vertex, b_vertex) = (id_of(a), id_of(b));
                edges.push(EdgeRecord { polygon: id, edge: k as u32, a, b, a_vertex, b_vertex });
            }
        }
        let mut offsets = vec![0u32; vertices.len() + 1];
        for e in &edges {
            offsets[e.a_vertex as usize + 1] += 1;
            offsets[e.b_vertex as usize + 1] += 1;
        }
        for i in 1..offsets.len() {
            offsets[i] += offsets[i - 1];
        }
        let mut fill = offsets.clone();
        let mut incident = vec![0u32; offsets[vertices.len()] as usize];
        for (i, e) in edges.iter().enumerate() {
            for v in [e.a_vertex, e.b_vertex] {
                incident[fill[v as usize] as usize] = i as u32;
                fill[v as usize] += 1;
            }
        }
        Topology { vertices, edges, offsets, incident }
    }

    fn incident(&self, v: u32) -> impl Iterator<Item = &EdgeRecord> {
        let range = self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize;
        self.incident[range].iter().map(|&e| &self.edges[e as usize])
    }
}

/// The distinct vertices bucketed in a uniform grid of cubes of side `cell`.
struct VertexGrid {
    origin: DVec3,
    cell: f64,
    /// Vertex ids sorted by cell, and each occupied cell's range in it.
    sorted: Vec<u32>,
    cells: HashMap<[i32; 3], (u32, u32)>,
}

impl VertexGrid {
    /// Cells about the median edge's length (a typical edge visits a few), never finer than
    /// [`MAX_CELLS_PER_AXIS`] across the vertices' box or than [`SLABS_PER_EDGE`] allows.
    fn new(topology: &Topology, tol: f64) -> VertexGrid {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for v in &topology.vertices {
            lo = lo.min(v.as_dvec3());
            hi = hi.max(v.as_dvec3());
        }
        let spans: Vec<f64> = topology.edges.iter().map(|e| (e.b - e.a).as_dvec3().abs().max_element()).collect();
        let mut sorted = spans.clone();
        let mid = sorted.len() / 2;
        let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
        let mut cell = median.max((hi - lo).max_element() / MAX_CELLS_PER_AXIS).max(tol * 4.0);
        // Long edges among many short ones walk many slabs: coarser cells until the walk is at
        // most a few slabs an edge on average (a hostile mesh of long slivers stays linear).
        while spans.iter().map(|s| (s / cell).ceil().max(1.0)).sum::<f64>() > SLABS_PER_EDGE * spans.len() as f64 {
            cell *= 2.0;
        }
        let origin = lo;
        let coord = |p: DVec3| ((p - origin) / cell).floor().as_ivec3().to_array();
        let mut keyed: Vec<([i32; 3], u32)> =
            topology.vertices.iter().enumerate().map(|(i, v)| (coord(v.as_dvec3()), i as u32)).collect();
        keyed.par_sort_unstable();
        let mut cells = HashMap::new();
        let mut start = 0;
        for i in 1..=keyed.len() {
            if i == keyed.len() || keyed[i].0 != keyed[start].0 {
                cells.insert(keyed[start].0, (start as u32, i as u32));
                start = i;
            }
        }
        VertexGrid { origin, cell, sorted: keyed.into_iter().map(|(_, v)| v).collect(), cells }
    }

    /// Calls `visit` with every vertex in the cells within `tol` of segment (a, b) (some more
    /// than once): the segment in slabs one cell long along its dominant axis, each slab's box.
    fn near_segment(&self, a: DVec3, b: DVec3, tol: f64, mut visit: impl FnMut(u32)) {
        let d = b - a;
        let slabs = (d.abs().max_element() / self.cell).ceil().clamp(1.0, 4.0 * MAX_CELLS_PER_AXIS) as u32;
        for s in 0..slabs {
            let (p, q) = (a + d * (s as f64 / slabs as f64), a + d * ((s + 1) as f64 / slabs as f64));
            let lo = ((p.min(q) - tol - self.origin) / self.cell).floor().as_ivec3();
            let hi = ((p.max(q) + tol - self.origin) / self.cell).floor().as_ivec3();
            for x in lo.x..=hi.x {
                for y in lo.y..=hi.y {
                    for z in lo.z..=hi.z {
                        if let Some(&(from, to)) = self.cells.get(&[x, y, z]) {
                            self.sorted[from as usize..to as usize].iter().for_each(|&v| visit(v));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::PolygonSoup;

    fn scene_of(quads: &[[Vec3; 4]]) -> Scene {
        let mut soup = PolygonSoup::new();
        let (m, o) = (soup.material("m", Vec3::ONE), soup.object("o"));
        for q in quads {
            soup.push_polygon(q, m, o);
        }
        crate::scene::from_soup(&soup)
    }

    fn v(x: f32, y: f32) -> Vec3 {
        Vec3::new(x, y, 0.0)
    }

    /// A wide quad below two narrow ones that split its top edge at x = 0.37: the classic T.
    fn tee() -> [[Vec3; 4]; 3] {
        [
            [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
            [v(0.0, 1.0), v(0.37, 1.0), v(0.37, 2.0), v(0.0, 2.0)],
            [v(0.37, 1.0), v(1.0, 1.0), v(1.0, 2.0), v(0.37, 2.0)],
        ]
    }

    #[test]
    fn a_vertex_inside_another_polygons_edge_makes_two_stretches() {
        let overlaps = edge_overlaps(&scene_of(&tee()));
        let hosted: Vec<_> = overlaps.iter().filter(|o| o.host == PolygonId::from_index(0)).collect();
        // The wide quad's top edge (2: (1,1) → (0,1)) hosts both narrow quads' bottom edges (0).
        assert_eq!(hosted.len(), 2, "{overlaps:?}");
        for (o, guest) in hosted.iter().zip([1, 2]) {
            assert_eq!((o.host_edge, o.guest, o.guest_edge), (2, PolygonId::from_index(guest), 0));
        }
        // Nothing else: the narrow quads share their edge x = 0.37 end to end.
        assert_eq!(overlaps.len(), 2, "{overlaps:?}");
    }

    #[test]
    fn shared_edges_touching_corners_and_near_misses_are_not_t_junctions() {
        let shared = [
            [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
            [v(0.0, 1.0), v(1.0, 1.0), v(1.0, 2.0), v(0.0, 2.0)],
        ];
        assert!(edge_overlaps(&scene_of(&shared)).is_empty());
        // A corner on the edge whose edges leave the line: it touches, nothing runs along.
        let corner = [
            [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
            [v(0.5, 1.0), v(0.8, 1.5), v(0.5, 2.0), v(0.2, 1.5)],
        ];
        assert!(edge_overlaps(&scene_of(&corner)).is_empty());
        // The narrow quads lifted off the edge by 100 tolerances: a real gap, not a T.
        let lift = 100.0 * T_JUNCTION_TOLERANCE as f32 * 2.0f32.sqrt() * 2.0;
        let mut gap = tee();
        for q in &mut gap[1..] {
            for p in q.iter_mut() {
                p.y += lift;
            }
        }
        assert!(edge_overlaps(&scene_of(&gap)).is_empty());
    }

    #[test]
    fn a_vertex_off_the_edge_by_rounding_is_still_on_it() {
        // The split point written in decimal: 0.37 and a y one ulp above 1.
        let mut tee = tee();
        let y = f32::from_bits(1.0f32.to_bits() + 1);
        tee[1][1].y = y;
        tee[2][0].y = y;
        assert_eq!(edge_overlaps(&scene_of(&tee)).iter().filter(|o| o.host.index() == 0).count(), 2);
    }

    #[test]
    fn overlapping_collinear_edges_without_a_shared_endpoint_are_found_both_ways() {
        // Two quads whose edges on y = 1 overlap over [0.5, 1]: each hosts the other.
        let quads = [
            [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
            [v(0.5, 1.0), v(1.5, 1.0), v(1.5, 2.0), v(0.5, 2.0)],
        ];
        let overlaps = edge_overlaps(&scene_of(&quads));
        let pairs: Vec<_> = overlaps.iter().map(|o| (o.host.index(), o.guest.index())).collect();
        assert_eq!(pairs, [(0, 1), (1, 0)], "{overlaps:?}");
    }
}
