//! Baked sets as the walkthrough draws them: in clusters of the scene's
//! [`ClusterTable`](crate::scene::ClusterTable) (docs/METHOD.md §5, "Clusters"). A bake samples
//! polygon ids and mirror-cell ids; what a frame draws for such a set is every draw cluster
//! holding one of its polygons (after the neighbourhood widening where the parameters ask for
//! it, `cluster_polygons`), and every cluster of a mirror one of whose cells it holds. The
//! database stores that (`SetIds::Clusters`): a set of draw clusters holds what the walkthrough
//! needs and nothing finer, so the kitchen's file is a sixth of its polygon sets' size and the
//! runtime converts nothing at load.

use roaring::RoaringBitmap;

use super::clusters::Clusters;
use super::database::{PvsDatabase, SetIds};
use super::mirrors::MirrorLayout;
use crate::ids::PolygonId;
use crate::scene::{ClusterTable, Scene, CLUSTER_TRIANGLES};

/// What turns one scene's sampled sets (polygon and mirror-cell ids) into draw clusters.
pub struct DrawSets<'s> {
    table: &'s ClusterTable,
    layout: MirrorLayout,
    /// Per mirror, its polygon ids (drawn whole when any of its cells is in a set).
    mirror_polygons: Vec<Vec<u32>>,
    /// The neighbourhoods sets are widened to (`cluster_polygons` > 0).
    widening: Option<Clusters>,
}

impl<'s> DrawSets<'s> {
    pub fn new(scene: &'s Scene, params: &super::BakeParams) -> DrawSets<'s> {
        DrawSets {
            table: scene.clusters(),
            layout: MirrorLayout::new(scene, params.mirror_grid, params.patch_grid),
            mirror_polygons: scene.mirrors.iter().map(|m| m.polygon_ids.iter().map(|id| id.0).collect()).collect(),
            widening: (params.cluster_polygons > 0).then(|| Clusters::of(scene, params.cluster_polygons)),
        }
    }

    /// The draw clusters of a sampled set.
    pub fn of(&self, set: &RoaringBitmap) -> RoaringBitmap {
        let base = self.layout.base_id;
        let mut polygons: RoaringBitmap = set.range(..base).collect();
        let mut mirrors_seen = vec![false; self.mirror_polygons.len()];
        for id in set.range(base..) {
            if let Some(c) = self.layout.decode(id) {
                mirrors_seen[c.mirror as usize] = true;
            }
        }
        for (m, _) in mirrors_seen.iter().enumerate().filter(|(_, seen)| **seen) {
            polygons.extend(self.mirror_polygons[m].iter().copied());
        }
        let Some(w) = &self.widening else { return self.table.clusters_of(&polygons, base) };
        // Widened, the set is whole widening clusters (its own polygons' among them). Each is an
        // id run, and so covers the run of draw clusters from its first polygon's to its last's:
        // work per cluster, where expanding to polygons cost work per polygon of every set.
        let mut out = RoaringBitmap::new();
        for k in &w.widened_clusters(&polygons, base) {
            let ids = w.members(k);
            let (first, last) = (PolygonId(ids.start), PolygonId(ids.end - 1));
            out.insert_range(self.table.cluster_of(first)..=self.table.cluster_of(last));
        }
        out
    }

    /// The unit of the sets [`DrawSets::of`] makes, as a database header records it.
    pub fn unit(&self) -> SetIds {
        SetIds::Clusters { clusters: self.table.count() as u32, triangles: CLUSTER_TRIANGLES }
    }
}

impl PvsDatabase {
    /// This database with every F and G set in draw clusters (beams and counts unchanged); a
    /// database already in clusters is returned as it is.
    pub fn in_clusters(self, scene: &Scene) -> PvsDatabase {
        if self.header.ids != SetIds::Polygons {
            return self;
        }
        use rayon::prelude::*;
        let convert = DrawSets::new(scene, &self.header.params);
        let mut db = self;
        db.cells.par_iter_mut().for_each(|c| c.patches.iter_mut().for_each(|s| *s = convert.of(s)));
        db.mirrors.par_iter_mut().for_each(|m| m.sets.iter_mut().for_each(|s| *s = convert.of(s)));
        db.header.ids = convert.unit();
        db
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::bundled as scene;

    #[test]
    fn a_polygon_becomes_its_cluster_and_a_mirror_cell_its_mirrors_clusters() {
        let s = scene("two-mirrors");
        let mut params = crate::pvs::BakeParams::for_scene(crate::pvs::Preset::Accurate, &s);
        params.cluster_polygons = 0;
        let convert = DrawSets::new(&s, &params);
        let table = s.clusters();
        let ordinary = (1..=s.polygon_count() as u32).find(|&id| s.mirror_of(PolygonId(id)).is_none()).unwrap();
        let one: RoaringBitmap = [ordinary].into_iter().collect();
        assert_eq!(convert.of(&one).iter().collect::<Vec<_>>(), vec![table.cluster_of(PolygonId(ordinary))]);
        // A cell of mirror 1 brings every cluster of mirror 1 and nothing else.
        let layout = MirrorLayout::new(&s, params.mirror_grid, params.patch_grid);
        let cell = layout.cell_id(crate::pvs::mirrors::MirrorCell { mirror: 1, i: 0, j: 0 });
        let got = convert.of(&[cell].into_iter().collect());
        let want: RoaringBitmap = s.mirrors[1].polygon_ids.iter().map(|&id| table.cluster_of(id)).collect();
        assert!(!want.is_empty());
        assert_eq!(got, want);
        assert!(convert.of(&RoaringBitmap::new()).is_empty());
    }

    #[test]
    fn the_sets_unit_is_the_scenes_cluster_table() {
        // What a converted database's header records, which a build with another table refuses.
        let s = scene("two-mirrors");
        let convert = DrawSets::new(&s, &crate::pvs::BakeParams::for_scene(crate::pvs::Preset::Accurate, &s));
        let clusters = s.clusters().count() as u32;
        assert!(clusters > 1);
        assert_eq!(convert.unit(), SetIds::Clusters { clusters, triangles: CLUSTER_TRIANGLES });
    }

    #[test]
    fn widening_comes_before_the_clusters() {
        let s = scene("paper-hall");
        let params = crate::pvs::BakeParams::for_scene(crate::pvs::Preset::Accurate, &s);
        assert!(params.cluster_polygons > 0);
        let convert = DrawSets::new(&s, &params);
        let widening = Clusters::of(&s, params.cluster_polygons);
        // The draw clusters of the widened polygon set, computed polygon by polygon.
        let by_polygons = |set: &RoaringBitmap| {
            let base = convert.layout.base_id;
            s.clusters().clusters_of(&widening.widen(set, base), base)
        };
        let set: RoaringBitmap = [1u32, 5000, 40_000].into_iter().collect();
        assert_eq!(convert.of(&set), by_polygons(&set));
        assert!(convert.of(&set).len() >= 3);
        // Seeded sets of every size, the scene's first and last polygon among them.
        let n = s.polygon_count() as u32;
        let mut rng = crate::util::Rng::for_stream(3, 0);
        for size in [1u32, 2, 10, 100, 1000, 20_000] {
            let mut set: RoaringBitmap = (0..size).map(|_| 1 + rng.below(n)).collect();
            set.insert(1);
            set.insert(n);
            assert_eq!(convert.of(&set), by_polygons(&set), "{size} ids");
        }
    }
}
