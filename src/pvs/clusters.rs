//! PVS granularity (docs/METHOD.md §8, sub-texel meshes): polygons grouped into small,
//! spatially compact clusters — runs of consecutive polygons of one object — and a sampled set
//! widened to every cluster near one it holds (same object, adjacent cells of a fine grid). A
//! bake texel then needs to hit one polygon of a neighbourhood, not every one: a mesh whose
//! triangles are all smaller than a texel is drawn where any of it is seen, and the silhouette
//! polygons that no sampled eye saw come with their neighbours. The price is drawing unseen
//! neighbours (`verify` measures both: PVS pixel error, and overestimation / polygons drawn).
//!
//! The widening is done once, when the bake turns its sampled sets into the draw clusters the
//! database stores (`super::draw_sets`); the neighbourhoods follow from the scene and
//! `cluster_polygons` alone.

use std::collections::HashMap;

use roaring::RoaringBitmap;

use crate::geometry::Aabb;
use crate::ids::PolygonId;
use crate::scene::Scene;

/// The extent cap of a cluster: the view region's diagonal over this (kitchen 0.5 m,
/// paper-hall 1.6 m, dense-sphere 0.27 m).
pub const CLUSTER_EXTENT_DIVISOR: f32 = 16.0;

/// The grid cell of the neighbourhoods: the view region's diagonal over this (kitchen 13 cm,
/// paper-hall 40 cm, dense-sphere 7 cm), a few bake texels' footprint at a few metres.
pub const NEIGHBOURHOOD_DIVISOR: f32 = 64.0;

/// Clusters as runs of polygon ids, each polygon's cluster, and each cluster's neighbourhood:
/// the clusters of the same object, facing the same way, whose boxes touch its own (candidates
/// from the 27 cells around it of a grid of view-region diagonal / [`NEIGHBOURHOOD_DIVISOR`]).
pub struct Clusters {
    cluster_of: Vec<u32>,
    /// Cluster k holds the polygons of indices `offsets[k]..offsets[k + 1]` (ids one more).
    offsets: Vec<u32>,
    near_offsets: Vec<u32>,
    near: Vec<u32>,
}

impl Clusters {
    /// Runs of consecutive polygons of one object, at most `max_polygons` long and no wider than
    /// the extent cap (the view region's diagonal / [`CLUSTER_EXTENT_DIVISOR`]): generators and
    /// modelling tools write a mesh's neighbouring polygons next to each other, so a run is a
    /// patch of surface.
    pub fn of(scene: &Scene, max_polygons: u32) -> Clusters {
        let diagonal = scene.view_region.size().length();
        let max_extent = (diagonal / CLUSTER_EXTENT_DIVISOR).max(1e-6);
        let cell_size = (diagonal / NEIGHBOURHOOD_DIVISOR).max(1e-6);
        let n = scene.polygon_count();
        let object = |i: usize| scene.polygon_object[i];
        let bounds_of = |i: usize| {
            let mut b = Aabb::EMPTY;
            scene.polygon_points(PolygonId::from_index(i)).for_each(|p| b.grow(p));
            b
        };
        let (mut cluster_of, mut offsets) = (vec![0u32; n], vec![0u32]);
        // Per cluster: (object, grid cell of its box's centre) and its box.
        let (mut keys, mut boxes): (Vec<(u32, [i64; 3])>, Vec<Aabb>) = (Vec::new(), Vec::new());
        let mut close = |first: usize, bounds: Aabb| {
            let cell = ((bounds.center() - scene.bounds.min) / cell_size).floor().as_i64vec3().to_array();
            keys.push((object(first), cell));
            boxes.push(bounds);
        };
        let mut bounds = Aabb::EMPTY;
        for (i, cluster) in cluster_of.iter_mut().enumerate() {
            let first = *offsets.last().expect("starts with 0") as usize;
            let mut grown = bounds;
            scene.polygon_points(PolygonId::from_index(i)).for_each(|p| grown.grow(p));
            let fits = i - first < max_polygons.max(1) as usize && grown.size().max_element() <= max_extent;
            if i > first && !(object(i) == object(first) && fits) {
                close(first, bounds);
                offsets.push(i as u32);
                grown = bounds_of(i);
            }
            *cluster = offsets.len() as u32 - 1;
            bounds = grown;
        }
        if n > 0 {
            close(*offsets.last().expect("starts with 0") as usize, bounds);
        }
        offsets.push(n as u32);
        let mut clusters = Clusters { cluster_of, offsets, near_offsets: vec![0], near: Vec::new() };
        let mut in_cell: HashMap<(u32, [i64; 3]), Vec<u32>> = HashMap::new();
        for (k, key) in keys.iter().enumerate() {
            in_cell.entry(*key).or_default().push(k as u32);
        }
        // Each cluster's summed vector area: a neighbour facing away (the far side of a thin
        // board, the inside of a cupboard) is no neighbour, even when it is close. Winding within
        // one object is what matters here, and meshes keep it even where scenes do not.
        let facing: Vec<glam::Vec3> = (0..clusters.count() as u32)
            .map(|k| clusters.members(k).map(|id| scene.polygon_vector_area(PolygonId(id))).sum())
            .collect();
        // A neighbour touches: its box meets this cluster's box grown by half its own size, so a
        // neighbourhood scales with the mesh's own density (a dense mesh's tiny clusters have
        // tiny neighbourhoods) instead of taking everything in a fixed radius.
        for (k, &(object, [x, y, z])) in keys.iter().enumerate() {
            let reach = boxes[k].size().max_element().max(0.0) * 0.5;
            let grown = Aabb::new(boxes[k].min - reach, boxes[k].max + reach);
            for d in 0..27i64 {
                let cell = [x + d % 3 - 1, y + (d / 3) % 3 - 1, z + d / 9 - 1];
                let near = |&&j: &&u32| {
                    let b = &boxes[j as usize];
                    j as usize == k
                        || (facing[j as usize].dot(facing[k]) > 0.0
                            && b.min.cmple(grown.max).all()
                            && b.max.cmpge(grown.min).all())
                };
                clusters.near.extend(in_cell.get(&(object, cell)).into_iter().flatten().filter(near));
            }
            clusters.near_offsets.push(clusters.near.len() as u32);
        }
        clusters
    }

    pub fn count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The polygon ids of cluster `k` (a run).
    pub fn members(&self, k: u32) -> std::ops::Range<u32> {
        self.offsets[k as usize] + 1..self.offsets[k as usize + 1] + 1
    }

    fn neighbourhood(&self, k: u32) -> &[u32] {
        &self.near[self.near_offsets[k as usize] as usize..self.near_offsets[k as usize + 1] as usize]
    }

    /// The clusters a set's polygon ids (below `first_other`) widen to: each id's cluster and
    /// that cluster's neighbourhood.
    pub fn widened_clusters(&self, set: &RoaringBitmap, first_other: u32) -> RoaringBitmap {
        let mut hit = RoaringBitmap::new();
        for id in set.range(1..first_other) {
            hit.insert(self.cluster_of[PolygonId(id).index()]);
        }
        let mut grown = hit.clone();
        for k in &hit {
            grown.extend(self.neighbourhood(k).iter().copied());
        }
        grown
    }

    /// `set` with every polygon id widened to every cluster of its cluster's neighbourhood; ids
    /// at or above `first_other` (mirror cells) are kept as they are.
    pub fn widen(&self, set: &RoaringBitmap, first_other: u32) -> RoaringBitmap {
        let mut out = set.clone();
        for k in &self.widened_clusters(set, first_other) {
            // A cluster is a run of ids: one range insert.
            out.insert_range(self.members(k));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_hall() -> Scene {
        crate::scene::bundled("paper-hall")
    }

    #[test]
    fn clusters_are_short_local_runs_of_one_object_covering_every_polygon() {
        let scene = paper_hall();
        let c = Clusters::of(&scene, 16);
        let max_extent = scene.view_region.size().length() / CLUSTER_EXTENT_DIVISOR;
        let mut next = 1;
        for k in 0..c.count() as u32 {
            let m = c.members(k);
            assert!(!m.is_empty() && m.len() <= 16);
            let object = scene.polygon_object[m.start as usize - 1];
            let mut bounds = Aabb::EMPTY;
            for id in m.clone() {
                assert_eq!(id, next, "clusters are consecutive runs tiling the ids");
                next += 1;
                assert_eq!(scene.polygon_object[id as usize - 1], object, "one object per cluster");
                assert_eq!(c.cluster_of[id as usize - 1], k);
                scene.polygon_points(PolygonId(id)).for_each(|p| bounds.grow(p));
            }
            // A lone polygon may be larger than the cap; a run never grows past it.
            assert!(m.len() == 1 || bounds.size().max_element() <= max_extent);
            assert!(c.neighbourhood(k).contains(&k), "a cluster is its own neighbour");
        }
        assert_eq!(next as usize, scene.polygon_count() + 1);
        assert!(c.count() < scene.polygon_count());
    }

    #[test]
    fn widening_adds_whole_clusters_and_keeps_other_ids() {
        // Clusters {1, 2, 3}, {4}, {5, 6, 7, 8}; clusters 0 and 1 are neighbours, 2 is alone.
        let c = Clusters {
            cluster_of: vec![0, 0, 0, 1, 2, 2, 2, 2],
            offsets: vec![0, 3, 4, 8],
            near_offsets: vec![0, 2, 4, 5],
            near: vec![0, 1, 1, 0, 2],
        };
        let set: RoaringBitmap = [2u32, 6, 7, 100].into_iter().collect();
        assert_eq!(c.widen(&set, 50).iter().collect::<Vec<_>>(), vec![1, 2, 3, 4, 5, 6, 7, 8, 100]);
        let lone: RoaringBitmap = [5u32].into_iter().collect();
        assert_eq!(c.widen(&lone, 50).iter().collect::<Vec<_>>(), vec![5, 6, 7, 8]);
        assert!(c.widen(&RoaringBitmap::new(), 50).is_empty());
    }
}
