//! Which side of each polygon is outside, for scenes whose winding cannot be trusted
//! (`shading.two_sided`): the free-space test needs it to tell "inside a sofa" from "in the
//! room" (docs/METHOD.md §8).
//!
//! Vertices are welded by position; polygons sharing an edge are oriented consistently with each
//! other (two polygons on a manifold edge must traverse it in opposite directions), component by
//! component. A component that is closed (every edge shared by exactly two of its polygons) and
//! orientable gets the orientation of positive enclosed volume: its normals point out. Open
//! surfaces (a wall quad, a table top without a body), non-manifold and non-orientable ones have
//! no inside and get [`Side::Unknown`].

use std::collections::{HashMap, VecDeque};

use glam::DVec3;

use crate::ids::PolygonId;
use crate::scene::Scene;

/// Where a polygon's declared winding (its Newell normal) points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Outward,
    Inward,
    /// Not part of a closed, orientable surface.
    Unknown,
}

/// Per polygon, which side is outside.
#[derive(Clone, Debug)]
pub struct Orientation {
    sides: Vec<Side>,
    /// Polygons in closed, orientable surfaces.
    pub closed_polygons: usize,
    /// Closed components whose winding had to be flipped in places to be consistent.
    pub repaired_components: usize,
}

impl Orientation {
    /// Every polygon as declared (a scene whose winding is trusted: front faces point out).
    pub fn declared(scene: &Scene) -> Orientation {
        let n = scene.polygon_count();
        Orientation { sides: vec![Side::Outward; n], closed_polygons: n, repaired_components: 0 }
    }

    pub fn side(&self, id: PolygonId) -> Side {
        self.sides[id.index()]
    }

    /// Repairs the winding of every closed surface of `scene` (see the module comment).
    pub fn repaired(scene: &Scene) -> Orientation {
        let n = scene.polygon_count();
        // Weld vertices by exact position: separately indexed copies of one corner are one vertex.
        let mut weld: HashMap<[u32; 3], u32> = HashMap::with_capacity(scene.positions.len());
        let canonical: Vec<u32> = scene
            .positions
            .iter()
            .map(|p| {
                let next = weld.len() as u32;
                *weld.entry(p.to_array().map(f32::to_bits)).or_insert(next)
            })
            .collect();
        // (edge key, polygon, traversed low → high): sorted, so an edge's uses are adjacent.
        let mut uses: Vec<(u64, u32, bool)> = Vec::with_capacity(scene.polygon_vertices.len());
        for p in 0..n {
            let vs = scene.polygon(PolygonId::from_index(p));
            for k in 0..vs.len() {
                let (a, b) = (canonical[vs[k] as usize], canonical[vs[(k + 1) % vs.len()] as usize]);
                if a != b {
                    uses.push(((a.min(b) as u64) << 32 | a.max(b) as u64, p as u32, a < b));
                }
            }
        }
        uses.sort_unstable();
        // Neighbours across manifold edges, and polygons touching an open or non-manifold edge.
        let mut open = vec![false; n];
        let mut links: Vec<(u32, u32, bool)> = Vec::new();
        let mut i = 0;
        while i < uses.len() {
            let mut j = i + 1;
            while j < uses.len() && uses[j].0 == uses[i].0 {
                j += 1;
            }
            match j - i {
                2 if uses[i].1 != uses[i + 1].1 => {
                    // Same direction on both sides: one of the two must be flipped.
                    links.push((uses[i].1, uses[i + 1].1, uses[i].2 == uses[i + 1].2));
                }
                _ => (i..j).for_each(|k| open[uses[k].1 as usize] = true),
            }
            i = j;
        }
        let mut adjacency: Vec<Vec<(u32, bool)>> = vec![Vec::new(); n];
        for &(a, b, flip) in &links {
            adjacency[a as usize].push((b, flip));
            adjacency[b as usize].push((a, flip));
        }
        let mut sides = vec![Side::Unknown; n];
        let (mut closed_polygons, mut repaired_components) = (0, 0);
        let mut flipped: Vec<Option<bool>> = vec![None; n];
        for start in 0..n {
            if flipped[start].is_some() {
                continue;
            }
            flipped[start] = Some(false);
            let (mut component, mut queue) = (vec![start], VecDeque::from([start]));
            let (mut closed, mut orientable) = (!open[start], true);
            while let Some(p) = queue.pop_front() {
                let fp = flipped[p].expect("queued polygons are oriented");
                for &(q, flip) in &adjacency[p] {
                    let want = fp ^ flip;
                    match flipped[q as usize] {
                        None => {
                            flipped[q as usize] = Some(want);
                            closed &= !open[q as usize];
                            component.push(q as usize);
                            queue.push_back(q as usize);
                        }
                        Some(have) => orientable &= have == want,
                    }
                }
            }
            if !(closed && orientable) {
                continue;
            }
            // Enclosed volume with the consistent winding (relative to the component's first
            // vertex, in f64: far from the origin the terms would cancel badly in f32).
            let origin = scene.positions[scene.polygon(PolygonId::from_index(start))[0] as usize].as_dvec3();
            let mut volume = 0.0;
            for &p in &component {
                let pts: Vec<DVec3> = scene
                    .polygon(PolygonId::from_index(p))
                    .iter()
                    .map(|&v| scene.positions[v as usize].as_dvec3() - origin)
                    .collect();
                let mut v = 0.0;
                for k in 1..pts.len() - 1 {
                    v += pts[0].dot(pts[k].cross(pts[k + 1]));
                }
                volume += if flipped[p] == Some(true) { -v } else { v };
            }
            if volume == 0.0 || !volume.is_finite() {
                continue;
            }
            let outward_when_unflipped = volume > 0.0;
            if component.iter().any(|&p| flipped[p] == Some(true)) {
                repaired_components += 1;
            }
            for &p in &component {
                let keeps = flipped[p] == Some(false);
                sides[p] = if keeps == outward_when_unflipped { Side::Outward } else { Side::Inward };
            }
            closed_polygons += component.len();
        }
        Orientation { sides, closed_polygons, repaired_components }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube (shared corners, OBJ faces wound outwards except those in `flip`) and a lone
    /// quad beside it, loaded as a scene.
    fn cube_and_quad(flip: &[usize]) -> Scene {
        cube_and_quad_scene(flip, false)
    }

    fn cube_and_quad_scene(flip: &[usize], two_sided: bool) -> Scene {
        let mut obj = String::new();
        for (x, y, z) in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)] {
            obj += &format!("v {x} {y} {z}\n");
        }
        obj += "v 3 0 0\nv 4 0 0\nv 4 1 0\nv 3 1 0\n";
        // Outward: -x, +x, -y, +y, -z, +z.
        let faces = [[1, 5, 8, 4], [2, 3, 7, 6], [1, 2, 6, 5], [4, 8, 7, 3], [1, 4, 3, 2], [5, 6, 7, 8]];
        for (k, f) in faces.iter().enumerate() {
            let mut f = f.to_vec();
            if flip.contains(&k) {
                f.reverse();
            }
            obj += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
        }
        obj += "f 9 10 11 12\n";
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let manifest = format!("name = \"cube\"\n[geometry]\nobj = \"m.obj\"\n[shading]\ntwo_sided = {two_sided}\n");
        std::fs::write(dir.path().join("scene.toml"), manifest).unwrap();
        crate::scene::load_scene(&dir.path().join("scene.toml")).unwrap()
    }

    #[test]
    fn inconsistent_cube_is_repaired_and_open_quad_is_unknown() {
        for flip in [vec![], vec![2], vec![0, 3, 5], vec![0, 1, 2, 3, 4, 5]] {
            let scene = cube_and_quad(&flip);
            let o = Orientation::repaired(&scene);
            for k in 0..6 {
                let want = if flip.contains(&k) { Side::Inward } else { Side::Outward };
                assert_eq!(o.side(PolygonId::from_index(k)), want, "flip {flip:?}, face {k}");
            }
            assert_eq!(o.side(PolygonId::from_index(6)), Side::Unknown);
            assert_eq!(o.closed_polygons, 6);
            assert_eq!(o.repaired_components, usize::from(!flip.is_empty() && flip.len() < 6));
        }
    }

    #[test]
    fn free_space_test_answers_for_a_two_sided_scene_with_inconsistent_winding() {
        let scene = cube_and_quad_scene(&[0, 3], true);
        let options = crate::world::PrepareOptions { cache_dir: None, ..Default::default() };
        let world = crate::world::World::prepare(scene, &options).unwrap();
        assert!(crate::tracer::free_space_testable(&world));
        assert!(crate::tracer::inside_solid(&world, glam::Vec3::splat(0.5)));
        assert!(crate::tracer::inside_solid(&world, glam::Vec3::new(0.1, 0.9, 0.2)));
        assert!(!crate::tracer::inside_solid(&world, glam::Vec3::new(2.0, 0.5, 0.5)));
        assert!(!crate::tracer::inside_solid(&world, glam::Vec3::new(0.5, 0.5, 3.0)));
        // In front of the open quad: it has no inside, so it cannot make a point solid.
        assert!(!crate::tracer::inside_solid(&world, glam::Vec3::new(3.5, 0.5, 0.1)));
    }
}
