//! The scene cut into clusters: the unit the walkthrough culls and draws (docs/METHOD.md §5,
//! "Clusters"). A cluster is a run of consecutive polygon ids — never mixing two mirrors, or a
//! mirror and another polygon — of at most [`CLUSTER_TRIANGLES`] fan triangles and at most
//! [`ClusterTable::max_extent`] across. Because it is an id range, a cluster is one contiguous
//! index range in every buffer that keeps polygons in id order (the raster frame's, grouped by
//! mirror), so a set of clusters becomes draw ranges without touching a polygon.
//!
//! Why id runs and not a meshlet builder: modelling tools and the generators write a mesh's
//! neighbouring polygons next to each other, so a run is already a patch of surface; a builder
//! that reorders triangles (meshoptimizer's) would need a second id order, and every set, the
//! PVS database's included, is kept in ids.

use std::ops::Range;

use roaring::RoaringBitmap;

use crate::geometry::Aabb;
use crate::ids::PolygonId;
use crate::scene::Scene;

/// Fan triangles per cluster at most: the trade between culling granularity and the clusters a
/// frame walks. Measured on the kitchen (benches/README.md, "Cluster size"): 64 drew 5 % fewer
/// polygons and 256 5 % more, with the frame's CPU within noise.
pub const CLUSTER_TRIANGLES: u32 = 128;

/// The extent cap: the view region's diagonal over this (kitchen 0.25 m, paper-hall 0.8 m). A
/// lone polygon may be larger; a run never grows past it.
pub const CLUSTER_EXTENT_DIVISOR: f32 = 32.0;

/// Every polygon's cluster, each cluster's id range, bounds and mirror.
#[derive(Clone, Debug, Default)]
pub struct ClusterTable {
    /// Cluster k holds the polygons of indices `offsets[k]..offsets[k + 1]` (ids one more).
    offsets: Vec<u32>,
    cluster_of: Vec<u32>,
    /// Bounds of each cluster's polygons (hidden ones included: a conservative box).
    pub bounds: Vec<Aabb>,
    /// The mirror each cluster's polygons belong to (`None`: ordinary polygons).
    pub mirror: Vec<Option<u32>>,
}

impl ClusterTable {
    /// The clusters of `scene`, each at most `max_triangles` fan triangles (at least one
    /// polygon) and [`ClusterTable::max_extent`] across.
    pub fn of(scene: &Scene, max_triangles: u32) -> ClusterTable {
        let max_extent = Self::max_extent(scene);
        let n = scene.polygon_count();
        let mut table = ClusterTable {
            offsets: vec![0],
            cluster_of: Vec::with_capacity(n),
            bounds: Vec::new(),
            mirror: Vec::new(),
        };
        // The open cluster: its box, fan triangles and mirror.
        let mut open: Option<(Aabb, u32, Option<u32>)> = None;
        for i in 0..n {
            let id = PolygonId::from_index(i);
            let mirror = scene.mirror_of(id).map(|m| m as u32);
            let mut own = Aabb::EMPTY;
            scene.polygon_points(id).for_each(|p| own.grow(p));
            let own_triangles = (scene.polygon(id).len() as u32).saturating_sub(2).max(1);
            if let Some((bounds, triangles, open_mirror)) = open.as_mut() {
                let grown = Aabb::new(bounds.min.min(own.min), bounds.max.max(own.max));
                let fits = *triangles + own_triangles <= max_triangles.max(1)
                    && grown.size().max_element() <= max_extent
                    && *open_mirror == mirror;
                if fits {
                    (*bounds, *triangles) = (grown, *triangles + own_triangles);
                    table.cluster_of.push(table.offsets.len() as u32 - 1);
                    continue;
                }
                table.close(*bounds, *open_mirror, i);
            }
            open = Some((own, own_triangles, mirror));
            table.cluster_of.push(table.offsets.len() as u32 - 1);
        }
        if let Some((bounds, _, mirror)) = open {
            table.close(bounds, mirror, n);
        }
        debug_assert_eq!(table.bounds.len(), table.count());
        debug_assert_eq!(table.mirror.len(), table.count());
        table
    }

    /// Ends the open cluster, whose polygons end before index `end`.
    fn close(&mut self, bounds: Aabb, mirror: Option<u32>, end: usize) {
        self.bounds.push(bounds);
        self.mirror.push(mirror);
        self.offsets.push(end as u32);
    }

    /// The extent cap of `scene`'s clusters.
    pub fn max_extent(scene: &Scene) -> f32 {
        (scene.view_region.size().length() / CLUSTER_EXTENT_DIVISOR).max(1e-6)
    }

    pub fn count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The cluster of polygon `id`.
    pub fn cluster_of(&self, id: PolygonId) -> u32 {
        self.cluster_of[id.index()]
    }

    /// The polygon ids of cluster `k`.
    pub fn members(&self, k: u32) -> Range<u32> {
        self.offsets[k as usize] + 1..self.offsets[k as usize + 1] + 1
    }

    /// The clusters holding the polygon ids of `set` below `first_other` (ids from there on,
    /// mirror cells, are not polygons).
    pub fn clusters_of(&self, set: &RoaringBitmap, first_other: u32) -> RoaringBitmap {
        let mut out = RoaringBitmap::new();
        let mut last = None;
        for id in set.range(1..first_other) {
            let Some(&k) = self.cluster_of.get(id as usize - 1) else { break };
            // Ids ascend, so a cluster's members come together: skip the repeats cheaply.
            if last != Some(k) {
                out.insert(k);
                last = Some(k);
            }
        }
        out
    }

    /// Every polygon id of the clusters in `clusters` (ascending).
    pub fn polygons_of(&self, clusters: impl IntoIterator<Item = u32>) -> Vec<PolygonId> {
        clusters.into_iter().flat_map(|k| self.members(k)).map(PolygonId).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::bundled as scene;

    #[test]
    fn clusters_tile_the_ids_in_bounded_runs_of_one_mirror_or_none() {
        for name in ["paper-hall", "two-mirrors", "CornellBox-Mirror"] {
            let scene = scene(name);
            let t = ClusterTable::of(&scene, 16);
            let cap = ClusterTable::max_extent(&scene);
            let mut next = 1;
            for k in 0..t.count() as u32 {
                let m = t.members(k);
                assert!(!m.is_empty());
                let (mut bounds, mut triangles) = (Aabb::EMPTY, 0);
                for id in m.clone() {
                    assert_eq!(id, next, "{name}: clusters are consecutive runs tiling the ids");
                    next += 1;
                    let p = PolygonId(id);
                    assert_eq!(t.cluster_of(p), k);
                    assert_eq!(
                        scene.mirror_of(p).map(|m| m as u32),
                        t.mirror[k as usize],
                        "{name}: one mirror or none"
                    );
                    scene.polygon_points(p).for_each(|q| bounds.grow(q));
                    triangles += scene.polygon(p).len() - 2;
                }
                assert_eq!(bounds, t.bounds[k as usize], "{name}: the box is the members' box");
                // A lone polygon may break the caps; a run never does.
                assert!(m.len() == 1 || (triangles <= 16 && bounds.size().max_element() <= cap), "{name} cluster {k}");
            }
            assert_eq!(next as usize, scene.polygon_count() + 1);
            // Paper-hall's wall strips and tiles group; two-mirrors' walls are each wider than the cap.
            assert!(
                name != "paper-hall" || 2 * t.count() < scene.polygon_count(),
                "{name}: {} clusters of {} polygons",
                t.count(),
                scene.polygon_count()
            );
            // A mirror's polygons are clusters of their own.
            for (mi, mirror) in scene.mirrors.iter().enumerate() {
                for id in &mirror.polygon_ids {
                    assert_eq!(t.mirror[t.cluster_of(*id) as usize], Some(mi as u32));
                }
            }
        }
    }

    #[test]
    fn a_set_maps_to_the_clusters_of_its_polygons_and_back_to_their_members() {
        let scene = scene("paper-hall");
        let t = ClusterTable::of(&scene, 16);
        let probe = [1u32, 2, 40, 41, 700];
        let mut set: RoaringBitmap = probe.into_iter().collect();
        // An id at or above `first_other` is a mirror cell, not a polygon.
        set.insert(1 << 30);
        let clusters = t.clusters_of(&set, 1 << 30);
        let expected: RoaringBitmap = probe.iter().map(|&id| t.cluster_of(PolygonId(id))).collect();
        assert_eq!(clusters, expected);
        let back = t.polygons_of(clusters.iter());
        assert!(probe.iter().all(|&id| back.contains(&PolygonId(id))));
        assert!(back.windows(2).all(|w| w[0] < w[1]), "ascending");
        let members: usize = clusters.iter().map(|k| t.members(k).len()).sum();
        assert_eq!(back.len(), members);
        assert!(t.clusters_of(&RoaringBitmap::new(), 1 << 30).is_empty());
    }
}
