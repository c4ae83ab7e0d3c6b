//! The diffuse-shading mesh: every polygon subdivided until no edge is longer than the scene's
//! subdivision length (paper §2), each triangle keeping its polygon's id. Both pipelines draw
//! and trace this mesh, so the diffuse component they interpolate is the same function.

use glam::Vec3;
use rayon::prelude::*;

use crate::ids::PolygonId;
use crate::scene::t_junctions::{edge_overlaps, polygon_edge, EdgeOverlap};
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
    /// Fan-triangle blocks of polygons that are not quads.
    fan_blocks: Vec<FanBlock>,
    /// The source's T-junction stretches ([`crate::scene::t_junctions`]) and the triangles
    /// that close them ([`fill_t_junction`]).
    pub t_junctions: usize,
    pub filler_triangles: usize,
    /// Polygons without area, left out (no ray hits them).
    pub polygons_without_area: usize,
}

/// One fan triangle's grid: its first vertex, k (splits per direction) and its edges' own
/// counts (ab, bc, ca), each ≤ k.
#[derive(Clone, Copy, Debug)]
struct FanBlock {
    first: u32,
    k: u32,
    n: [u32; 3],
}

/// How a polygon's shading vertices are laid out.
#[derive(Clone, Copy, Debug, Default)]
enum Layout {
    /// Hidden polygon: no vertices.
    #[default]
    None,
    /// A quad's (nu + 1) × (nv + 1) bilinear grid starting at `base`; its sides' own counts
    /// (p0p1, p1p2, p3p2, p0p3).
    Grid { base: u32, nu: u32, nv: u32, n: [u32; 4] },
    /// Fan triangle k (of p0, p_{k+1}, p_{k+2}) is `fan_blocks[first + k]`.
    Fan { first: u32 },
}

#[derive(Default)]
struct Piece {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// (nu, nv, side counts) for a quad grid, or the fan triangles' blocks (local vertices).
    grid: Option<(u32, u32, [u32; 4])>,
    fans: Vec<FanBlock>,
    /// Triangles appended by [`fill_t_junction`] (after the grid's or the fans' own).
    filler: usize,
}

impl ShadingMesh {
    pub fn build(scene: &Scene, max_edge: f32) -> ShadingMesh {
        Self::build_closing(scene, max_edge, &edge_overlaps(scene))
    }

    /// [`ShadingMesh::build`] closing the given T-junction stretches (sorted) only.
    pub fn build_closing(scene: &Scene, max_edge: f32, overlaps: &[EdgeOverlap]) -> ShadingMesh {
        let pieces: Vec<(PolygonId, Vec3, Piece)> = scene
            .drawn_polygon_ids()
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&id| {
                let pts: Vec<Vec3> = scene.polygon_points(id).collect();
                let n = vector_area(&pts).normalize_or_zero();
                if has_no_area(&pts) {
                    // No ray hits it, but a rasteriser clipping it at the frustum's sides may
                    // make a sliver with a fragment: it is not drawn.
                    return (id, n, Piece::default());
                }
                let mut piece = subdivide_polygon(&pts, max_edge);
                let first = overlaps.partition_point(|o| o.host < id);
                for o in overlaps[first..].iter().take_while(|o| o.host == id) {
                    let host = polygon_edge(scene, id, o.host_edge);
                    fill_t_junction(&mut piece, host, polygon_edge(scene, o.guest, o.guest_edge), max_edge);
                }
                (id, n, piece)
            })
            .collect();
        let mut mesh = ShadingMesh {
            layouts: vec![Layout::None; scene.polygon_count()],
            t_junctions: overlaps.len(),
            ..Default::default()
        };
        for (id, n, piece) in pieces {
            mesh.filler_triangles += piece.filler;
            mesh.polygons_without_area += piece.triangles.is_empty() as usize;
            let base = mesh.positions.len() as u32;
            mesh.layouts[id.index()] = match piece.grid {
                Some((nu, nv, n)) => Layout::Grid { base, nu, nv, n },
                None if piece.fans.is_empty() => Layout::None,
                None => {
                    let first = mesh.fan_blocks.len() as u32;
                    mesh.fan_blocks.extend(piece.fans.iter().map(|f| FanBlock { first: base + f.first, ..*f }));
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
    /// analytically, then its vertex values are blended linearly. Where boundary vertices were
    /// moved to their edge's own points (a side split fewer ways than the grid), the point is
    /// located among the triangles touching the boundary, the only ones that moved.
    pub fn interpolate(&self, scene: &Scene, polygon: PolygonId, fan: u32, b: glam::Vec2, values: &[Vec3]) -> Vec3 {
        let blend = |a: u32, b_: u32, c: u32, w1: f32, w2: f32| {
            values[a as usize] * (1.0 - w1 - w2) + values[b_ as usize] * w1 + values[c as usize] * w2
        };
        match self.layouts[polygon.index()] {
            Layout::None => Vec3::ZERO,
            Layout::Grid { base, nu, nv, n } => {
                let (s, t) = quad_param(scene, polygon, fan, b);
                let (x, y) = (s * nu as f32, t * nv as f32);
                let i = (x.floor() as i64).clamp(0, nu as i64 - 1) as u32;
                let j = (y.floor() as i64).clamp(0, nv as i64 - 1) as u32;
                let at = |i: u32, j: u32| base + j * (nu + 1) + i;
                let moved = n[0] != nu || n[2] != nu || n[1] != nv || n[3] != nv;
                if moved && (i == 0 || j == 0 || i + 1 == nu || j + 1 == nv) {
                    // The cells touching a side: rows 0 and nv − 1, columns 0 and nu − 1.
                    let ring = (0..nv)
                        .flat_map(|j| {
                            let cols: Vec<u32> =
                                if j == 0 || j + 1 == nv { (0..nu).collect() } else { vec![0, nu - 1] };
                            cols.into_iter().map(move |i| (i, j))
                        })
                        .flat_map(|(i, j)| {
                            [[(i, j), (i + 1, j), (i + 1, j + 1)], [(i, j), (i + 1, j + 1), (i, j + 1)]]
                        });
                    let param = |(i, j): (u32, u32)| grid_param(nu, nv, n, i, j);
                    return locate(ring, param, (s as f64, t as f64), |(i, j)| at(i, j), values);
                }
                let (fs, ft) = ((x - i as f32).clamp(0.0, 1.0), (y - j as f32).clamp(0.0, 1.0));
                if fs >= ft {
                    blend(at(i, j), at(i + 1, j), at(i + 1, j + 1), fs - ft, ft)
                } else {
                    blend(at(i, j), at(i + 1, j + 1), at(i, j + 1), fs, ft - fs)
                }
            }
            Layout::Fan { first } => {
                let FanBlock { first: vbase, k, n } = self.fan_blocks[(first + fan) as usize];
                let (x, y) = (b.x * k as f32, b.y * k as f32);
                let r = (y.floor() as i64).clamp(0, k as i64 - 1) as u32;
                let i = (x.floor() as i64).clamp(0, (k - 1 - r) as i64) as u32;
                let (fx, fy) = ((x - i as f32).max(0.0), (y - r as f32).max(0.0));
                let at = |(r, i): (u32, u32)| vbase + r * (k + 1) - r * r.saturating_sub(1) / 2 + i;
                // Any cell touching the boundary: row 0, column 0 or the last two diagonals.
                if n != [k; 3] && (r == 0 || i == 0 || i + r + 2 >= k) {
                    let ring = (0..k).flat_map(move |r| {
                        let cols: Vec<u32> =
                            if r == 0 { (0..k).collect() } else { vec![0, (k - r).saturating_sub(2), k - r - 1] };
                        cols.into_iter().flat_map(move |i| {
                            let up = [(r, i), (r, i + 1), (r + 1, i)];
                            let down = (i + 1 < k - r).then_some([(r, i + 1), (r + 1, i + 1), (r + 1, i)]);
                            std::iter::once(up).chain(down)
                        })
                    });
                    let param = |(r, i): (u32, u32)| fan_param(k, n, r, i);
                    return locate(ring, param, (b.x as f64, b.y as f64), at, values);
                }
                if fx + fy <= 1.0 || i + r + 1 >= k {
                    blend(at((r, i)), at((r, i + 1)), at((r + 1, i)), fx.min(1.0), fy.min(1.0 - fx.min(1.0)))
                } else {
                    blend(at((r, i + 1)), at((r + 1, i + 1)), at((r + 1, i)), fy - 1.0 + fx, 1.0 - fx)
                }
            }
        }
    }
}

/// Blends `values` over the triangle of `candidates` (grid vertices) that contains point `x`
/// of the parameter plane, by its barycentrics there: the one whose smallest barycentric is
/// largest, so a point just outside every triangle (the tracer's edge slack) takes the nearest.
/// Triangles degenerate in the parameter plane cover nothing and are skipped.
fn locate<V: Copy>(
    candidates: impl Iterator<Item = [V; 3]>,
    param: impl Fn(V) -> (f64, f64),
    x: (f64, f64),
    index: impl Fn(V) -> u32,
    values: &[Vec3],
) -> Vec3 {
    let mut best: Option<(f64, [V; 3], f64, f64)> = None;
    for tri in candidates {
        let [p0, p1, p2] = tri.map(&param);
        let (e1, e2, d) = ((p1.0 - p0.0, p1.1 - p0.1), (p2.0 - p0.0, p2.1 - p0.1), (x.0 - p0.0, x.1 - p0.1));
        let det = e1.0 * e2.1 - e1.1 * e2.0;
        if det == 0.0 {
            continue;
        }
        let w1 = (d.0 * e2.1 - d.1 * e2.0) / det;
        let w2 = (e1.0 * d.1 - e1.1 * d.0) / det;
        let score = w1.min(w2).min(1.0 - w1 - w2);
        if best.is_none_or(|b| score > b.0) {
            best = Some((score, tri, w1, w2));
        }
    }
    let Some((_, [a, b, c], w1, w2)) = best else { return Vec3::ZERO };
    let (w1, w2) = (w1 as f32, w2 as f32);
    values[index(a) as usize] * (1.0 - w1 - w2) + values[index(b) as usize] * w1 + values[index(c) as usize] * w2
}

fn splits(len: f32, max_edge: f32) -> u32 {
    ((len / max_edge).ceil() as u32).clamp(1, MAX_SPLITS)
}

/// The endpoints of edge (a, b) in a canonical order (by their bits, -0 read as +0), and
/// whether that order is (b, a): every function of an edge below goes through it, so two
/// polygons sharing the edge, in either direction, compute the same floats.
fn canonical(a: Vec3, b: Vec3) -> (Vec3, Vec3, bool) {
    let key = |v: Vec3| (v + Vec3::ZERO).to_array().map(f32::to_bits);
    if key(a) <= key(b) {
        (a, b, false)
    } else {
        (b, a, true)
    }
}

/// How many pieces edge (a, b) is split into: a function of the edge alone, never of the
/// polygon, so both polygons along a shared edge place the same vertices on it (no T-junction,
/// which the rasteriser's vertex snapping opens into a crack).
fn edge_splits(a: Vec3, b: Vec3, max_edge: f32) -> u32 {
    let (p, q, _) = canonical(a, b);
    splits((q - p).length(), max_edge)
}

/// Point j of the n + 1 points dividing edge (a, b), counted from a; the endpoints exactly.
fn edge_point(a: Vec3, b: Vec3, j: u32, n: u32) -> Vec3 {
    if j == 0 {
        return a;
    }
    if j == n {
        return b;
    }
    let (p, q, flipped) = canonical(a, b);
    let j = if flipped { n - j } else { j };
    p + (q - p) * (j as f32 / n as f32)
}

/// Which of an edge's n + 1 points grid point i of k along it moves to: the nearest, so the map
/// is monotone and (as n ≤ k) reaches every point. Grid points sharing one become degenerate
/// triangles, kept so that the mesh stays conforming (after snapping they fill what would be a
/// crack).
fn snap(i: u32, k: u32, n: u32) -> u32 {
    (2 * i * n + k) / (2 * k)
}

/// Parameters of fan-grid vertex (row r, column i) of a triangle split k ways whose edges
/// (ab, bc, ca) are split `n` ways: (s, t) with the point a + s(b − a) + t(c − a), boundary
/// vertices moved to their edge's points.
fn fan_param(k: u32, n: [u32; 3], r: u32, i: u32) -> (f64, f64) {
    let snapped = |m: u32, e: usize| snap(m, k, n[e]) as f64 / n[e] as f64;
    if r == 0 {
        (snapped(i, 0), 0.0)
    } else if i == 0 {
        (0.0, 1.0 - snapped(k - r, 2))
    } else if i + r == k {
        let u = snapped(r, 1);
        (1.0 - u, u)
    } else {
        (i as f64 / k as f64, r as f64 / k as f64)
    }
}

/// Parameters of quad-grid vertex (i, j) of an nu × nv grid whose edges (p0p1, p1p2, p3p2,
/// p0p3) are split `n` ways, boundary vertices moved to their edge's points.
fn grid_param(nu: u32, nv: u32, n: [u32; 4], i: u32, j: u32) -> (f64, f64) {
    let (s, t) = (i as f64 / nu as f64, j as f64 / nv as f64);
    if j == 0 || j == nv {
        let e = if j == 0 { 0 } else { 2 };
        (snap(i, nu, n[e]) as f64 / n[e] as f64, t)
    } else if i == 0 || i == nu {
        let e = if i == 0 { 3 } else { 1 };
        (s, snap(j, nv, n[e]) as f64 / n[e] as f64)
    } else {
        (s, t)
    }
}

/// How many shading triangles [`subdivide_polygon`] makes of `pts`, by the same rule without
/// making them (f64: the count of a polygon the budget refuses may exceed any integer type).
/// The quad's grid, or each fan triangle's k² with k its largest edge count — the fan's
/// diagonals included, which for a polygon of many vertices are far longer than its sides.
pub(crate) fn triangle_count(pts: &[Vec3], max_edge: f32) -> f64 {
    if pts.len() == 4 {
        let (_, nu, nv) = quad_grid(pts, max_edge);
        return 2.0 * nu as f64 * nv as f64;
    }
    (1..pts.len().saturating_sub(1))
        .map(|f| {
            let (a, b, c) = (pts[0], pts[f], pts[f + 1]);
            let k = edge_splits(a, b, max_edge).max(edge_splits(b, c, max_edge)).max(edge_splits(c, a, max_edge));
            k as f64 * k as f64
        })
        .sum()
}

/// A quad's split counts per side (0→1, 1→2, 3→2, 0→3) and its bilinear grid (nu, nv): each
/// at least both opposite sides' counts.
fn quad_grid(pts: &[Vec3], max_edge: f32) -> ([u32; 4], u32, u32) {
    let n = [
        edge_splits(pts[0], pts[1], max_edge),
        edge_splits(pts[1], pts[2], max_edge),
        edge_splits(pts[3], pts[2], max_edge),
        edge_splits(pts[0], pts[3], max_edge),
    ];
    (n, n[0].max(n[2]), n[1].max(n[3]))
}

/// Whether every fan triangle of the polygon is degenerate, its corners on one line (tested
/// exactly: differences of f32 points at a scene's scale, and their products, fit f64).
fn has_no_area(pts: &[Vec3]) -> bool {
    let o = pts[0].as_dvec3();
    pts.windows(2).skip(1).all(|e| (e[0].as_dvec3() - o).cross(e[1].as_dvec3() - o) == glam::DVec3::ZERO)
}

fn subdivide_polygon(pts: &[Vec3], max_edge: f32) -> Piece {
    if pts.len() == 4 {
        // A quad: a bilinear grid (exact for planar parallelograms and keeps tiles regular),
        // each side's vertices those of the side alone ([`edge_splits`]); nu, nv ≥ both
        // opposite sides' counts.
        let (n, nu, nv) = quad_grid(pts, max_edge);
        let mut positions = Vec::with_capacity(((nu + 1) * (nv + 1)) as usize);
        for j in 0..=nv {
            let t = j as f32 / nv as f32;
            let a = pts[0].lerp(pts[3], t);
            let b = pts[1].lerp(pts[2], t);
            for i in 0..=nu {
                positions.push(if j == 0 {
                    edge_point(pts[0], pts[1], snap(i, nu, n[0]), n[0])
                } else if j == nv {
                    edge_point(pts[3], pts[2], snap(i, nu, n[2]), n[2])
                } else if i == 0 {
                    edge_point(pts[0], pts[3], snap(j, nv, n[3]), n[3])
                } else if i == nu {
                    edge_point(pts[1], pts[2], snap(j, nv, n[1]), n[1])
                } else {
                    a.lerp(b, i as f32 / nu as f32)
                });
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
        return Piece { positions, triangles, grid: Some((nu, nv, n)), fans: Vec::new(), filler: 0 };
    }
    // Otherwise: fan triangulation, each triangle split uniformly into k² triangles, k the
    // largest of its edges' counts, its boundary vertices those of each edge alone (the fan's
    // diagonals included, so neighbouring fan triangles conform too).
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut fans = Vec::new();
    for f in 1..pts.len() - 1 {
        let (a, b, c) = (pts[0], pts[f], pts[f + 1]);
        let n = [edge_splits(a, b, max_edge), edge_splits(b, c, max_edge), edge_splits(c, a, max_edge)];
        let k = n[0].max(n[1]).max(n[2]);
        let base = positions.len() as u32;
        fans.push(FanBlock { first: base, k, n });
        // Row r has k - r + 1 points: a + (i/k)(b - a) + (r/k)(c - a).
        let mut row_start = Vec::with_capacity(k as usize + 1);
        for r in 0..=k {
            row_start.push(positions.len() as u32 - base);
            for i in 0..=(k - r) {
                let p = if r == 0 {
                    edge_point(a, b, snap(i, k, n[0]), n[0])
                } else if i == 0 {
                    edge_point(c, a, snap(k - r, k, n[2]), n[2])
                } else if i + r == k {
                    edge_point(b, c, snap(r, k, n[1]), n[1])
                } else {
                    let (s, t) = (i as f32 / k as f32, r as f32 / k as f32);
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
    Piece { positions, triangles, grid: None, fans, filler: 0 }
}

/// Closes a T-junction stretch: the host edge (a, b) carries its own shading vertices
/// ([`edge_point`]), the guest edge running along it carries others, and rasterised the two
/// chains of vertices, each snapped on its own, leave slivers between them that cover a pixel
/// centre now and then (the background shows through). The strip of triangles between the two
/// chains over the shared stretch (each rung joining a vertex of one chain to the next vertex
/// of either, in order along the edge) covers every such sliver; in exact arithmetic it has no
/// area. It is the host's (its id, normal and lighting), so it stays in the host's index range
/// and cluster. The rasteriser draws both windings (no culling), so the slivers' orientation,
/// which depends on the view, does not matter.
fn fill_t_junction(piece: &mut Piece, host: (Vec3, Vec3), guest: (Vec3, Vec3), max_edge: f32) {
    let chain = |(a, b): (Vec3, Vec3)| -> Vec<Vec3> {
        let n = edge_splits(a, b, max_edge);
        (0..=n).map(|j| edge_point(a, b, j, n)).collect()
    };
    let (a, d) = (host.0.as_dvec3(), (host.1 - host.0).as_dvec3());
    let along = |p: Vec3| (p.as_dvec3() - a).dot(d) / d.length_squared();
    let p_chain = chain(host);
    let mut q_chain = chain(guest);
    if along(guest.0) > along(guest.1) {
        q_chain.reverse();
    }
    let (tp, tq): (Vec<f64>, Vec<f64>) =
        (p_chain.iter().map(|&p| along(p)).collect(), q_chain.iter().map(|&p| along(p)).collect());
    let (t0, t1) = (tq[0].max(0.0), tq[tq.len() - 1].min(1.0));
    if t0 >= t1 {
        return;
    }
    // Each chain from its last vertex at or before the stretch to its first at or after it.
    let span = |t: &[f64]| {
        let start = t.iter().rposition(|&x| x <= t0).unwrap_or(0);
        let end = t.iter().position(|&x| x >= t1).unwrap_or(t.len() - 1).max(start);
        (start, end)
    };
    let ((mut i, i_end), (mut j, j_end)) = (span(&tp), span(&tq));
    let (i_start, j_start, base) = (i, j, piece.positions.len() as u32);
    let p_at = |i: usize| base + (i - i_start) as u32;
    let q_at = |j: usize| base + (i_end - i_start + 1 + j - j_start) as u32;
    let same = |x: Vec3, y: Vec3| {
        (x + Vec3::ZERO).to_array().map(f32::to_bits) == (y + Vec3::ZERO).to_array().map(f32::to_bits)
    };
    let push = |piece: &mut Piece, tri: [u32; 3], pts: [Vec3; 3]| {
        if !(same(pts[0], pts[1]) || same(pts[1], pts[2]) || same(pts[0], pts[2])) {
            piece.triangles.push(tri);
            piece.filler += 1;
        }
    };
    let triangles_before = piece.triangles.len();
    piece.positions.extend_from_slice(&p_chain[i_start..=i_end]);
    piece.positions.extend_from_slice(&q_chain[j_start..=j_end]);
    while i < i_end || j < j_end {
        if i < i_end && (j >= j_end || tp[i + 1] <= tq[j + 1]) {
            push(piece, [p_at(i), q_at(j), p_at(i + 1)], [p_chain[i], q_chain[j], p_chain[i + 1]]);
            i += 1;
        } else {
            push(piece, [p_at(i), q_at(j), q_at(j + 1)], [p_chain[i], q_chain[j], q_chain[j + 1]]);
            j += 1;
        }
    }
    if piece.triangles.len() == triangles_before {
        // The two chains coincide vertex for vertex: nothing to close.
        piece.positions.truncate(base as usize);
    }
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
#[path = "mesh_tests.rs"]
mod tests;
