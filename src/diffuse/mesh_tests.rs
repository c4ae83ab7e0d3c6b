//! Unit tests of the shading mesh (src/diffuse/mesh.rs): subdivision, interpolation, and the
//! conforming boundaries that keep the rasteriser from opening cracks (issue 13).

use super::*;
use crate::scene::builder::PolygonSoup;
use crate::scene::t_junctions::edge_overlaps;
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
    let scene = crate::scene::from_soup(&soup);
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
        // Legs split 2 ways in a 3-way grid (max_edge 1) move grid points by up to half a piece,
        // so edges touching them may reach 2 × max_edge; a side's own pieces stay ≤ max_edge.
        assert!(longest_edge(&p) <= 2.0 * max_edge.min(2.0 * 2f32.sqrt()) + 1e-5, "max_edge {max_edge}");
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

/// Signed areas of a piece's triangles along `normal` (negative: folded over).
fn signed_areas(p: &Piece, normal: Vec3) -> Vec<f32> {
    p.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| p.positions[i as usize]);
            0.5 * (b - a).cross(c - a).dot(normal)
        })
        .collect()
}

/// Moving boundary vertices to their side's own points must not fold a triangle over (the mesh
/// must still tile the polygon once): over random triangles and quads and lengths, which give
/// every mix of side counts below the grid's, no signed area is negative and they sum to the
/// polygon's area.
#[test]
fn moved_boundary_vertices_fold_nothing() {
    let mut rng = Rng::new(11);
    let mut moved = 0;
    for case in 0..400 {
        let r = |rng: &mut Rng| Vec3::new(rng.next_f32() * 4.0, rng.next_f32() * 4.0, 0.0);
        let pts: Vec<Vec3> = if case % 2 == 0 {
            vec![r(&mut rng), r(&mut rng), r(&mut rng)]
        } else {
            // A convex quad: a rectangle with its corners jittered.
            let (w, h) = (0.5 + 3.0 * rng.next_f32(), 0.5 + 3.0 * rng.next_f32());
            let j = |rng: &mut Rng| Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, 0.0) * 0.4;
            vec![
                j(&mut rng),
                Vec3::new(w, 0.0, 0.0) + j(&mut rng),
                Vec3::new(w, h, 0.0) + j(&mut rng),
                Vec3::new(0.0, h, 0.0) + j(&mut rng),
            ]
        };
        let n = vector_area(&pts);
        if n.length() < 0.05 {
            continue;
        }
        let normal = n.normalize();
        let max_edge = 0.2 + rng.next_f32();
        let p = subdivide_polygon(&pts, max_edge);
        let areas = signed_areas(&p, normal);
        let total = n.length();
        let worst = areas.iter().copied().fold(0.0, f32::min);
        assert!(
            worst >= -1e-5 * total,
            "case {case}: a triangle folded over ({worst}) in {pts:?}, max_edge {max_edge}"
        );
        let sum: f32 = areas.iter().sum();
        assert!((sum - total).abs() < 1e-4 * total, "case {case}: area {sum} vs {total}");
        let grid_moves = p.grid.is_some_and(|(nu, nv, n)| n != [nu, nv, nu, nv]);
        moved += usize::from(grid_moves || p.fans.iter().any(|f| f.n != [f.k; 3]));
    }
    assert!(moved > 100, "only {moved} cases moved a boundary vertex: the test would test nothing");
}

/// Shading vertices of `piece` on segment (a, b), by their bits.
fn on_segment(p: &Piece, a: Vec3, b: Vec3) -> std::collections::BTreeSet<[u32; 3]> {
    let (a64, d) = (a.as_dvec3(), b.as_dvec3() - a.as_dvec3());
    p.positions
        .iter()
        .filter(|v| {
            let w = v.as_dvec3() - a64;
            let s = w.dot(d) / d.length_squared();
            (-1e-6..=1.0 + 1e-6).contains(&s) && (w - d * s).length() < 1e-5 * d.length()
        })
        .map(|v| v.to_array().map(f32::to_bits))
        .collect()
}

/// The cause of issue 13's cracks: each polygon was split by its own longest edge, so a short
/// side shared with a long polygon got that polygon's count on one side and its own on the
/// other (a T-junction the rasteriser's snapping opens). Now both sides of every shared edge —
/// in either direction, from a triangle, a quad, a pentagon's fan and its diagonals — carry
/// the same vertices, bit for bit, as many as the edge alone asks for.
#[test]
fn shared_edges_carry_the_same_vertices_on_both_sides() {
    let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    let long = [v(0.0, 0.0), v(10.0, 0.3), v(0.1, 1.0)];
    let quad = [v(0.1, 1.0), v(-1.0, 1.1), v(-0.9, -0.1), v(0.0, 0.0)];
    let pent = [v(10.0, 0.3), v(11.0, 0.7), v(11.3, 1.6), v(10.6, 2.2), v(0.1, 1.0)];
    let max_edge = 0.3;
    let (pl, pq, pp) =
        (subdivide_polygon(&long, max_edge), subdivide_polygon(&quad, max_edge), subdivide_polygon(&pent, max_edge));
    for (x, y, a, b) in [(&pl, &pq, long[2], long[0]), (&pl, &pp, long[1], long[2])] {
        let (sx, sy) = (on_segment(x, a, b), on_segment(y, a, b));
        assert_eq!(sx, sy, "edge {a} - {b}");
        assert_eq!(sx.len() as u32, edge_splits(a, b, max_edge) + 1, "edge {a} - {b}");
    }
    // The pentagon's fan diagonals are shared by two of its own fan triangles.
    for f in 1..pent.len() - 2 {
        let per_fan: Vec<_> = (f - 1..=f)
            .map(|g| {
                on_segment(&subdivide_polygon(&[pent[0], pent[g + 1], pent[g + 2]], max_edge), pent[0], pent[f + 1])
            })
            .collect();
        assert_eq!(per_fan[0], per_fan[1], "diagonal {f}");
    }
    // The old rule (the long triangle's own k on every side) put 35 points on the quad's side.
    let k_old = splits((long[1] - long[0]).length(), max_edge);
    assert!(k_old + 1 > on_segment(&pl, long[2], long[0]).len() as u32);
}

/// Issue 22's crack at a source T-junction. A rasteriser snaps every vertex on its own, the same
/// position always to the same point: modelled here by moving each distinct position by its
/// own random offset, far larger than a real snap so that the slivers are wide enough to hit.
/// A wide quad whose top edge two narrow quads split at x = 0.37 (each side with its own
/// shading vertices along the edge): points along the edge fall between the two sides' chains
/// without the filler, and never with it.
#[test]
fn t_junctions_stay_closed_when_every_vertex_snaps_on_its_own() {
    let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    let mut soup = PolygonSoup::new();
    let (m, o) = (soup.material("m", Vec3::ONE), soup.object("o"));
    soup.push_polygon(&[v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)], m, o);
    soup.push_polygon(&[v(0.0, 1.0), v(0.37, 1.0), v(0.37, 2.0), v(0.0, 2.0)], m, o);
    // A triangle and its fan: the filler's guest chain from a fan-split edge.
    soup.push_polygon(&[v(0.37, 1.0), v(1.0, 1.0), v(0.37, 2.0)], m, o);
    let scene = crate::scene::from_soup(&soup);
    let overlaps = edge_overlaps(&scene);
    assert_eq!(overlaps.len(), 2, "{overlaps:?}");
    let uncovered = |mesh: &ShadingMesh| {
        let mut rng = Rng::new(11);
        let eps = 2e-3;
        let mut offsets: std::collections::HashMap<[u32; 3], glam::Vec2> = Default::default();
        let snapped: Vec<glam::Vec2> = mesh
            .positions
            .iter()
            .map(|p| {
                let jitter = *offsets
                    .entry(p.to_array().map(f32::to_bits))
                    .or_insert_with(|| glam::Vec2::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5) * 2.0 * eps);
                p.truncate() + jitter
            })
            .collect();
        let inside = |q: glam::Vec2, [a, b, c]: [glam::Vec2; 3]| {
            let (d1, d2, d3) = ((b - a).perp_dot(q - a), (c - b).perp_dot(q - b), (a - c).perp_dot(q - c));
            (d1 >= 0.0 && d2 >= 0.0 && d3 >= 0.0) || (d1 <= 0.0 && d2 <= 0.0 && d3 <= 0.0)
        };
        let mut missed = 0;
        for i in 10..=990 {
            for k in -8..=8 {
                let q = glam::Vec2::new(i as f32 * 1e-3, 1.0 + k as f32 * eps / 4.0);
                if !mesh.triangles.iter().any(|t| inside(q, t.map(|i| snapped[i as usize]))) {
                    missed += 1;
                }
            }
        }
        missed
    };
    let open = ShadingMesh::build_closing(&scene, 0.3, &[]);
    let closed = ShadingMesh::build(&scene, 0.3);
    assert_eq!((open.t_junctions, open.filler_triangles), (0, 0));
    assert_eq!(closed.t_junctions, 2);
    assert!(closed.filler_triangles > 0);
    // Same triangles apart from the filler, which is its host's.
    assert_eq!(closed.triangles.len(), open.triangles.len() + closed.filler_triangles);
    assert!(closed.triangle_polygon.windows(2).all(|w| w[0] <= w[1]));
    let (missed_open, missed_closed) = (uncovered(&open), uncovered(&closed));
    assert!(missed_open > 100, "the model must show the crack: {missed_open} points missed");
    assert_eq!(missed_closed, 0, "{missed_closed} points fell into a crack ({missed_open} without the filler)");
}

/// A polygon without area (a repeated corner, or every corner on one line) gets no triangles,
/// as no ray hits it: a rasteriser clipping one may make a sliver with a fragment (staircase2,
/// polygon 30246 at 1024×768). A thin polygon with area keeps its triangles.
#[test]
fn polygons_without_area_are_not_drawn() {
    let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    let mut soup = PolygonSoup::new();
    let (m, o) = (soup.material("m", Vec3::ONE), soup.object("o"));
    soup.push_polygon(&[v(0.0, 0.0), v(3.0, 0.0), v(0.0, 0.0)], m, o);
    soup.push_polygon(&[v(0.0, 1.0), v(1.0, 1.0), v(2.5, 1.0), v(1.5, 1.0)], m, o);
    soup.push_polygon(&[v(0.0, 2.0), v(3.0, 2.0), v(3.0, 2.0 + 1e-6)], m, o);
    soup.push_polygon(&[v(0.0, 3.0), v(3.0, 3.0), v(3.0, 4.0), v(0.0, 4.0)], m, o);
    let scene = crate::scene::from_soup(&soup);
    let mesh = ShadingMesh::build(&scene, 0.5);
    // Ids are 1-based (0 is the background).
    let triangles = |id: u32| mesh.triangle_polygon.iter().filter(|p| p.0 == id).count();
    assert_eq!((triangles(1), triangles(2)), (0, 0));
    assert!(triangles(3) > 0 && triangles(4) > 0);
    let layout = |id: u32| &mesh.layouts[crate::ids::PolygonId(id).index()];
    assert!(matches!(layout(1), Layout::None) && matches!(layout(2), Layout::None));
    assert!(mesh.vertex_polygon.iter().all(|p| p.0 >= 3), "no vertices for the polygons without area");
}
