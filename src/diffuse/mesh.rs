//! The diffuse-shading mesh: every polygon subdivided until no edge is longer than the scene's
//! subdivision length (paper §2), each triangle keeping its polygon's id. Both pipelines draw
//! and trace this mesh, so the diffuse component they interpolate is the same function.

use glam::Vec3;
use rayon::prelude::*;

use crate::ids::PolygonId;
use crate::scene::{vector_area, Scene};

/// Most subdivisions along one polygon edge (a guard against absurd subdivision lengths).
pub(crate) const MAX_SPLITS: u32 = 512;

#[derive(Clone, Debug, Default)]
pub struct ShadingMesh {
    pub positions: Vec<Vec3>,
    /// Unit normal of each vertex's polygon (zero for degenerate polygons).
    pub normals: Vec<Vec3>,
    /// Polygon of each vertex (vertices are not shared between polygons).
    pub vertex_polygon: Vec<PolygonId>,
    pub triangles: Vec<[u32; 3]>,
    pub triangle_polygon: Vec<PolygonId>,
    /// Per polygon index: how its shading vertices are laid out (for [`ShadingMesh::interpolate`]).
    layouts: Vec<Layout>,
    /// Fan-triangle blocks `(first vertex, splits)` of polygons that are not quads.
    fan_blocks: Vec<(u32, u32)>,
}

/// How a polygon's shading vertices are laid out.
#[derive(Clone, Copy, Debug, Default)]
enum Layout {
    /// Hidden polygon: no vertices.
    #[default]
    None,
    /// A quad's (nu + 1) × (nv + 1) bilinear grid starting at `base`.
    Grid { base: u32, nu: u32, nv: u32 },
    /// Fan triangle k (of p0, p_{k+1}, p_{k+2}) is `fan_blocks[first + k]`.
    Fan { first: u32 },
}

struct Piece {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// (nu, nv) for a quad grid, or per fan triangle (first local vertex, splits).
    grid: Option<(u32, u32)>,
    fans: Vec<(u32, u32)>,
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
        let mut mesh = ShadingMesh { layouts: vec![Layout::None; scene.polygon_count()], ..Default::default() };
        for (id, n, piece) in pieces {
            let base = mesh.positions.len() as u32;
            mesh.layouts[id.index()] = match piece.grid {
                Some((nu, nv)) => Layout::Grid { base, nu, nv },
                None => {
                    let first = mesh.fan_blocks.len() as u32;
                    mesh.fan_blocks.extend(piece.fans.iter().map(|&(v, k)| (base + v, k)));
                    Layout::Fan { first }
                }
            };
            mesh.positions.extend_from_slice(&piece.positions);
            mesh.normals.extend(std::iter::repeat_n(n, piece.positions.len()));
            mesh.vertex_polygon.extend(std::iter::repeat_n(id, piece.positions.len()));
            for t in piece.triangles {
                mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
                mesh.triangle_polygon.push(id);
            }
        }
        mesh
    }

    /// Interpolates per-vertex `values` at a point of polygon `polygon` given by fan triangle
    /// `fan` (p0, p_{fan+1}, p_{fan+2}) and barycentrics (b1, b2) in it, exactly as the
    /// rasteriser interpolates the shading mesh: the sub-triangle containing the point is found
    /// analytically, then its vertex values are blended linearly.
    pub fn interpolate(&self, scene: &Scene, polygon: PolygonId, fan: u32, b: glam::Vec2, values: &[Vec3]) -> Vec3 {
        let blend = |a: u32, b_: u32, c: u32, w1: f32, w2: f32| {
            values[a as usize] * (1.0 - w1 - w2) + values[b_ as usize] * w1 + values[c as usize] * w2
        };
        match self.layouts[polygon.index()] {
            Layout::None => Vec3::ZERO,
            Layout::Grid { base, nu, nv } => {
                let (s, t) = quad_param(scene, polygon, fan, b);
                let (x, y) = (s * nu as f32, t * nv as f32);
                let i = (x.floor() as i64).clamp(0, nu as i64 - 1) as u32;
                let j = (y.floor() as i64).clamp(0, nv as i64 - 1) as u32;
                let (fs, ft) = ((x - i as f32).clamp(0.0, 1.0), (y - j as f32).clamp(0.0, 1.0));
                let at = |i: u32, j: u32| base + j * (nu + 1) + i;
                if fs >= ft {
                    blend(at(i, j), at(i + 1, j), at(i + 1, j + 1), fs - ft, ft)
                } else {
                    blend(at(i, j), at(i + 1, j + 1), at(i, j + 1), fs, ft - fs)
                }
            }
            Layout::Fan { first } => {
                let (vbase, k) = self.fan_blocks[(first + fan) as usize];
                let (x, y) = (b.x * k as f32, b.y * k as f32);
                let r = (y.floor() as i64).clamp(0, k as i64 - 1) as u32;
                let i = (x.floor() as i64).clamp(0, (k - 1 - r) as i64) as u32;
                let (fx, fy) = ((x - i as f32).max(0.0), (y - r as f32).max(0.0));
                let at = |r: u32, i: u32| vbase + r * (k + 1) - r * r.saturating_sub(1) / 2 + i;
                if fx + fy <= 1.0 || i + r + 1 >= k {
                    blend(at(r, i), at(r, i + 1), at(r + 1, i), fx.min(1.0), fy.min(1.0 - fx.min(1.0)))
                } else {
                    blend(at(r, i + 1), at(r + 1, i + 1), at(r + 1, i), fy - 1.0 + fx, 1.0 - fx)
                }
            }
        }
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
        return Piece { positions, triangles, grid: Some((nu, nv)), fans: Vec::new() };
    }
    // Otherwise: fan triangulation, each triangle split uniformly into k² triangles.
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut fans = Vec::new();
    for f in 1..pts.len() - 1 {
        let (a, b, c) = (pts[0], pts[f], pts[f + 1]);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let k = splits(longest, max_edge);
        let base = positions.len() as u32;
        fans.push((base, k));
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
    Piece { positions, triangles, grid: None, fans }
}

/// Bilinear parameters (s, t) of a point of quad `polygon` given in fan-triangle barycentrics.
/// Exact for parallelograms; otherwise refined by Newton steps on the bilinear map.
fn quad_param(scene: &Scene, polygon: PolygonId, fan: u32, b: glam::Vec2) -> (f32, f32) {
    let p: Vec<Vec3> = scene.polygon_points(polygon).collect();
    // Fan 0 is (p0, p1, p2), fan 1 is (p0, p2, p3); for a parallelogram p2 = p1 + p3 − p0.
    let (mut s, mut t) = if fan == 0 { (b.x + b.y, b.y) } else { (b.x, b.x + b.y) };
    let target = if fan == 0 {
        p[0] + b.x * (p[1] - p[0]) + b.y * (p[2] - p[0])
    } else {
        p[0] + b.x * (p[2] - p[0]) + b.y * (p[3] - p[0])
    };
    let skew = p[2] - p[1] - p[3] + p[0];
    if skew.length_squared() > 1e-12 * (p[2] - p[0]).length_squared() {
        for _ in 0..4 {
            let a = p[0].lerp(p[3], t);
            let bb = p[1].lerp(p[2], t);
            let f = a.lerp(bb, s) - target;
            let ds = bb - a;
            let dt = (p[3] - p[0]).lerp(p[2] - p[1], s);
            // Least squares on the 3-D residual: solve [ds dt]·(δs, δt) = −f.
            let (a11, a12, a22) = (ds.dot(ds), ds.dot(dt), dt.dot(dt));
            let det = a11 * a22 - a12 * a12;
            if det.abs() < 1e-20 {
                break;
            }
            let (r1, r2) = (-f.dot(ds), -f.dot(dt));
            s += (a22 * r1 - a12 * r2) / det;
            t += (a11 * r2 - a12 * r1) / det;
        }
    }
    (s.clamp(0.0, 1.0), t.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::PolygonSoup;
    use crate::util::Rng;

    /// Interpolating the vertex positions must give back the point itself: the lookup finds the
    /// right sub-triangle and the right weights.
    #[test]
    fn interpolate_positions_reconstructs_points() {
        let mut soup = PolygonSoup::new();
        let (m, o) = (soup.material("m", Vec3::ONE), soup.object("o"));
        soup.quad(Vec3::new(0.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0), m, o);
        soup.push_polygon(
            &[Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.5, 1.0, 0.2), Vec3::new(2.7, 1.1, 1.9), Vec3::new(-0.2, 1.0, 1.5)],
            m,
            o,
        );
        soup.push_polygon(&[Vec3::new(5.0, 0.0, 0.0), Vec3::new(7.0, 0.0, 0.0), Vec3::new(6.0, 2.0, 0.0)], m, o);
        let pent: Vec<Vec3> = (0..5)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / 5.0;
                Vec3::new(10.0 + 2.0 * a.cos(), 2.0 * a.sin(), 0.0)
            })
            .collect();
        soup.push_polygon(&pent, m, o);
        let text = "name = \"t\"\n[geometry]\ngenerator = \"box-door\"\n";
        let manifest = crate::scene::manifest::Manifest::from_str(text, std::path::Path::new("t.toml")).unwrap();
        let mut scene = crate::scene::build_scene(&manifest, std::path::Path::new("."), None).unwrap();
        scene.positions = soup.positions.clone();
        scene.polygon_offsets = soup.offsets.clone();
        scene.polygon_vertices = soup.vertices.clone();
        scene.polygon_material = soup.material.clone();
        scene.polygon_object = soup.object.clone();
        scene.polygon_mirror = vec![crate::scene::NO_MIRROR; 4];
        scene.polygon_hidden = vec![false; 4];
        let mesh = ShadingMesh::build(&scene, 0.37);
        let mut rng = Rng::new(3);
        for id in scene.polygon_ids() {
            let pts: Vec<Vec3> = scene.polygon_points(id).collect();
            let planar = id.0 != 2;
            for _ in 0..500 {
                let fan = rng.below(pts.len() as u32 - 2);
                let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
                if b1 + b2 > 1.0 {
                    (b1, b2) = (1.0 - b1, 1.0 - b2);
                }
                let (a, b, c) = (pts[0], pts[fan as usize + 1], pts[fan as usize + 2]);
                let p = a * (1.0 - b1 - b2) + b * b1 + c * b2;
                let q = mesh.interpolate(&scene, id, fan, glam::Vec2::new(b1, b2), &mesh.positions);
                // A skewed quad's grid is not the fan's plane: allow the surfaces' distance.
                let tol = if planar { 1e-4 } else { 0.06 };
                assert!((p - q).length() < tol, "polygon {}: {p} vs {q}", id.0);
            }
        }
    }

    fn area(p: &Piece) -> f32 {
        p.triangles
            .iter()
            .map(|t| {
                (p.positions[t[1] as usize] - p.positions[t[0] as usize])
                    .cross(p.positions[t[2] as usize] - p.positions[t[0] as usize])
                    .length()
                    * 0.5
            })
            .sum()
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
        let pts: Vec<Vec3> = (0..5)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / 5.0;
                Vec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        let p = subdivide_polygon(&pts, 100.0);
        assert_eq!(p.triangles.len(), 3);
    }
}
