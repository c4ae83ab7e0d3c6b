//! PVS granularity (issue: sub-texel meshes): polygons grouped into small, spatially compact
//! clusters — runs of consecutive ids of one object — and every baked set widened to whole
//! clusters. A dense mesh of which a face render hits only some triangles is then drawn whole
//! where any of it is seen, at the price of drawing what the cluster's unseen neighbours add
//! (`verify` measures both: PVS pixel error, and overestimation / polygons drawn).
//!
//! Clusters are runs of ids, so a widened set is a union of ranges: roaring stores it as runs.

use roaring::RoaringBitmap;

use crate::geometry::Aabb;
use crate::ids::PolygonId;
use crate::scene::Scene;

/// Per polygon, the id range `[first, end)` of its cluster.
pub struct Clusters {
    /// `ranges[k]` = (first id, end id) of cluster k, ascending and disjoint.
    ranges: Vec<(u32, u32)>,
}

impl Clusters {
    /// Runs of consecutive polygons of one object, at most `max_polygons` long and no wider than
    /// a sixteenth of the view region's diagonal (so a cluster stays local to what is seen).
    pub fn of(scene: &Scene, max_polygons: u32) -> Clusters {
        let max_extent = scene.view_region.size().length() / 16.0;
        let mut ranges = Vec::new();
        let (mut first, mut bounds) = (1u32, Aabb::EMPTY);
        for id in scene.polygon_ids() {
            let mut grown = bounds;
            scene.polygon_points(id).for_each(|p| grown.grow(p));
            let same_object = id.0 > first && scene.polygon_object[id.index()] == scene.polygon_object[id.index() - 1];
            let fits = id.0 - first < max_polygons && grown.size().max_element() <= max_extent;
            if id.0 > first && !(same_object && fits) {
                ranges.push((first, id.0));
                first = id.0;
                bounds = Aabb::EMPTY;
                scene.polygon_points(id).for_each(|p| bounds.grow(p));
            } else {
                bounds = grown;
            }
        }
        let end = scene.polygon_count() as u32 + 1;
        if first < end {
            ranges.push((first, end));
        }
        Clusters { ranges }
    }

    pub fn count(&self) -> usize {
        self.ranges.len()
    }

    /// The cluster range holding polygon `id`.
    fn range_of(&self, id: PolygonId) -> (u32, u32) {
        let k = self.ranges.partition_point(|r| r.1 <= id.0);
        self.ranges[k]
    }

    /// `set` with every polygon id widened to its whole cluster; ids at or above `first_other`
    /// (mirror cells) are kept as they are.
    pub fn widen(&self, set: &RoaringBitmap, first_other: u32) -> RoaringBitmap {
        let mut out = set.clone();
        let mut covered_to = 0u32;
        for id in set.range(1..first_other) {
            if id < covered_to {
                continue;
            }
            let (a, b) = self.range_of(PolygonId(id));
            out.insert_range(a..b);
            covered_to = b;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_hall() -> Scene {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
        crate::scene::load_scene(&p).unwrap()
    }

    #[test]
    fn clusters_are_short_runs_of_one_object_covering_every_polygon() {
        let scene = paper_hall();
        let c = Clusters::of(&scene, 16);
        let max_extent = scene.view_region.size().length() / 16.0;
        let mut next = 1;
        for &(a, b) in &c.ranges {
            assert_eq!(a, next, "clusters tile the ids");
            assert!(b > a && b - a <= 16);
            let object = scene.polygon_object[a as usize - 1];
            let mut bounds = Aabb::EMPTY;
            for id in a..b {
                assert_eq!(scene.polygon_object[id as usize - 1], object, "one object per cluster");
                scene.polygon_points(PolygonId(id)).for_each(|p| bounds.grow(p));
            }
            // A lone polygon may be larger than the cap; a run never grows past it.
            assert!(b - a == 1 || bounds.size().max_element() <= max_extent);
            next = b;
        }
        assert_eq!(next as usize, scene.polygon_count() + 1);
        assert!(c.count() < scene.polygon_count() && c.count() * 16 >= scene.polygon_count());
    }

    #[test]
    fn widening_adds_whole_clusters_and_keeps_other_ids() {
        let c = Clusters { ranges: vec![(1, 4), (4, 5), (5, 9)] };
        let set: RoaringBitmap = [2u32, 6, 7, 100].into_iter().collect();
        let wide = c.widen(&set, 50);
        assert_eq!(wide.iter().collect::<Vec<_>>(), vec![1, 2, 3, 5, 6, 7, 8, 100]);
        assert!(c.widen(&RoaringBitmap::new(), 50).is_empty());
    }
}
