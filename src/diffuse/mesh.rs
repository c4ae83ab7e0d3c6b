//! The diffuse-shading mesh: every polygon subdivided until no edge is longer than the scene's
//! subdivision length (paper §2), each triangle keeping its polygon's id. Both pipelines draw
//! and trace this mesh, so the diffuse component they interpolate is the same function.

use glam::Vec3;
use rayon::prelude::*;

use crate::ids::PolygonId;
use crate::scene::{vector_area, Scene};

/// Most subdivisions along one polygon edge (a guard against absurd subdivision lengths).
const MAX_SPLITS: u32 = 512;

#[derive(Clone, Debug, Default)]
pub struct ShadingMesh {
    pub positions: Vec<Vec3>,
    /// Unit normal of each vertex's polygon (zero for degenerate polygons).
    pub normals: Vec<Vec3>,
    /// Polygon of each vertex (vertices are not shared between polygons).
    pub vertex_polygon: Vec<PolygonId>,
    pub triangles: Vec<[u32; 3]>,
    pub triangle_polygon: Vec<PolygonId>,
}

struct Piece {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl ShadingMesh {
    pub fn build(scene: &Scene, max_edge: f32) -> ShadingMesh {
        let pieces: Vec<(PolygonId, Vec3, Piece)> = scene
            .drawn_polygon_ids()
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&id| {
                let pts: Vec<Vec3> = scene.polygon_points(id).collect();
                let n = vector_area(&pts).normalize_or_zero();
                (id, n, subdivide_polygon(&pts, max_edge))
            })
            .collect();
        let mut mesh = ShadingMesh::default();
        for (id, n, piece) in pieces {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend_from_slice(&piece.positions);
            mesh.normals.extend(std::iter::repeat(n).take(piece.positions.len()));
            mesh.vertex_polygon.extend(std::iter::repeat(id).take(piece.positions.len()));
            for t in piece.triangles {
                mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
                mesh.triangle_polygon.push(id);
            }
        }
        mesh
    }

    pub fn triangle_points(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }
}

fn splits(len: f32, max_edge: f32) -> u32 {
    ((len / max_edge).ceil() as u32).clamp(1, MAX_SPLITS)
}

fn subdivide_polygon(pts: &[Vec3], max_edge: f32) -> Piece {
    if pts.len() == 4 {
        // A quad: a bilinear grid (exact for planar parallelograms and keeps tiles regular).
        let nu = splits((pts[1] - pts[0]).length().max((pts[2] - pts[3]).length()), max_edge);
        let nv = splits((pts[3] - pts[0]).length().max((pts[2] - pts[1]).length()), max_edge);
        let mut positions = Vec::with_capacity(((nu + 1) * (nv + 1)) as usize);
        for j in 0..=nv {
            let t = j as f32 / nv as f32;
            let a = pts[0].lerp(pts[3], t);
            let b = pts[1].lerp(pts[2], t);
            for i in 0..=nu {
                // Exact corners: lerp at 0 and 1 returns the endpoints bit for bit.
                positions.push(a.lerp(b, i as f32 / nu as f32));
            }
        }
        let mut triangles = Vec::with_capacity((2 * nu * nv) as usize);
        let at = |i: u32, j: u32| j * (nu + 1) + i;
        for j in 0..nv {
            for i in 0..nu {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        return Piece { positions, triangles };
    }
    // Otherwise: fan triangulation, each triangle split uniformly into k² triangles.
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for f in 1..pts.len() - 1 {
        let (a, b, c) = (pts[0], pts[f], pts[f + 1]);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let k = splits(longest, max_edge);
        let base = positions.len() as u32;
        // Row r has k - r + 1 points: a + (i/k)(b - a) + (r/k)(c - a).
        let mut row_start = Vec::with_capacity(k as usize + 1);
        for r in 0..=k {
            row_start.push(positions.len() as u32 - base);
            for i in 0..=(k - r) {
                let (s, t) = (i as f32 / k as f32, r as f32 / k as f32);
                let p = if s == 0.0 && t == 0.0 {
                    a
                } else if s == 1.0 {
                    b
                } else if t == 1.0 {
                    c
                } else {
                    a + s * (b - a) + t * (c - a)
                };
                positions.push(p);
            }
        }
        for r in 0..k {
            for i in 0..(k - r) {
                let p0 = base + row_start[r as usize] + i;
                let p1 = p0 + 1;
                let q0 = base + row_start[r as usize + 1] + i;
                triangles.push([p0, p1, q0]);
                if i + 1 < k - r {
                    triangles.push([p1, q0 + 1, q0]);
                }
            }
        }
    }
    Piece { positions, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(p: &Piece) -> f32 {
        p.triangles.iter().map(|t| (p.positions[t[1] as usize] - p.positions[t[0] as usize]).cross(p.positions[t[2] as usize] - p.positions[t[0] as usize]).length() * 0.5).sum()
    }

    fn longest_edge(p: &Piece) -> f32 {
        p.triangles
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
            .map(|(a, b)| (p.positions[a as usize] - p.positions[b as usize]).length())
            .fold(0.0, f32::max)
    }

    #[test]
    fn quad_subdivision_keeps_area_and_bounds_edges() {
        let q = [Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 1.0)];
        let p = subdivide_polygon(&q, 0.5);
        assert!((area(&p) - 3.0).abs() < 1e-4);
        // Cells are 0.5 × 0.5; their diagonals are the longest edges.
        assert!(longest_edge(&p) <= 0.5 * 2f32.sqrt() + 1e-5);
        assert_eq!(p.triangles.len(), 2 * 6 * 2);
    }

    #[test]
    fn triangle_subdivision_keeps_area_and_bounds_edges() {
        let t = [Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)];
        for max_edge in [10.0, 1.0, 0.3] {
            let p = subdivide_polygon(&t, max_edge);
            assert!((area(&p) - 2.0).abs() < 1e-4, "max_edge {max_edge}");
            assert!(longest_edge(&p) <= max_edge.min(2.0 * 2f32.sqrt()) + 1e-5);
        }
        let p = subdivide_polygon(&t, 1.0);
        assert_eq!(p.triangles.len(), 9);
    }

    #[test]
    fn pentagon_is_fanned() {
        let pts: Vec<Vec3> = (0..5).map(|k| { let a = k as f32 * std::f32::consts::TAU / 5.0; Vec3::new(a.cos(), a.sin(), 0.0) }).collect();
        let p = subdivide_polygon(&pts, 100.0);
        assert_eq!(p.triangles.len(), 3);
    }
}
