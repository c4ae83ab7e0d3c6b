//! From-region visibility by ray sampling (the reference PVS sets will be measured against).

mod common;

use glam::Vec3;
use mirrorvis::geometry::{Aabb, Rect3};
use mirrorvis::tracer::{visible_from_region, Region, RegionQuery};

#[test]
fn box_door_region_sees_room_b_through_the_door_and_never_its_hidden_face() {
    let w = common::world("box-door");
    let s = &w.scene;
    // Origins in room A, rays through the door opening.
    let door = Rect3::new(Vec3::new(1.5, 0.0, 4.05), Vec3::X * 1.0, Vec3::Y * 2.0);
    let q = RegionQuery {
        origins: Region::Box(Aabb::new(Vec3::new(1.0, 0.5, 1.0), Vec3::new(3.0, 1.8, 3.0))),
        target: door,
        rays: 20_000,
        seed: 7,
        beyond: None,
        free_origins: false,
    };
    let vis = visible_from_region(&w, &q);
    assert_eq!(vis.rays, 20_000);
    let object = |id: &mirrorvis::ids::PolygonId| s.objects[s.polygon_object[id.index()] as usize].as_str();
    let b_hits: u32 = vis.hits.iter().filter(|(id, _)| object(id) == "b_walls").map(|(_, n)| *n).sum();
    assert!(b_hits as f64 > 0.9 * vis.rays as f64, "{b_hits}");
    assert!(vis.hits.keys().all(|id| object(id) != "divider_b"), "room B's face of the divider is hidden from room A");
    // Deterministic, and a different seed samples differently.
    assert_eq!(visible_from_region(&w, &q), vis);
    assert_ne!(visible_from_region(&w, &RegionQuery { seed: 8, ..q }).hits, vis.hits);
}

#[test]
fn reflected_beam_counts_only_what_lies_beyond_the_mirror() {
    let w = common::world("mirror-45");
    let m = &w.scene.mirrors[0];
    // Origins behind the mirror (its back side), through the mirror rectangle, beyond the plane:
    // the reflected beam of a viewer in front sees the target wall.
    let behind = Rect3::new(m.rect.origin - m.plane.normal * 1.0, m.rect.u, m.rect.v);
    let q = RegionQuery {
        origins: Region::Rect(behind),
        target: m.rect,
        rays: 5_000,
        seed: 1,
        beyond: Some((m.plane, 0)),
        free_origins: false,
    };
    let vis = visible_from_region(&w, &q);
    assert!(!vis.hits.contains_key(&mirrorvis::ids::PolygonId(1)), "the mirror itself is excluded");
    // Only the target wall is in front of the mirror; the rest of the beam sees the background.
    assert!(vis.hits.keys().all(|id| id.0 >= 2));
    let tiles: u32 = vis.hits.values().sum();
    assert!(tiles > 0 && tiles + vis.misses == vis.rays, "{tiles} + {} of {}", vis.misses, vis.rays);
    // The wall's near tiles subtend more of the beam than its far ones: more than half are hit.
    assert!(vis.hits.len() > 32, "{}", vis.hits.len());
}

#[test]
fn paper_hall_is_deterministic_from_its_seed() {
    let a = mirrorvis::scene::load_scene(&common::manifest("paper-hall")).unwrap();
    let b = mirrorvis::scene::load_scene(&common::manifest("paper-hall")).unwrap();
    assert_eq!(a.content_hash(), b.content_hash());
    assert_eq!(a.polygon_count(), 23_872);
    assert!(a.polygon_ids().all(|id| a.polygon(id).len() == 4), "all quadrilaterals");
    let other = mirrorvis::scene::generate::paper_hall::paper_hall(7, 23_872).unwrap();
    assert_eq!(other.polygon_count(), 23_872);
    assert_ne!(other.positions, mirrorvis::scene::generate::paper_hall::paper_hall(2000, 23_872).unwrap().positions);
}

#[test]
fn a_wall_on_the_mirror_plane_is_not_seen_in_the_mirror() {
    // A mirror laid on a wall (coplanar, as staircase2's wallpaper panel is): a reflected beam
    // must see what lies beyond the plane by the clip epsilon, never the wall itself. (verify's
    // G miss rate on staircase2 was 0.27 until this held.)
    let obj = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv -2 -2 0\nv 2 -2 0\nv 2 2 0\nv -2 2 0\nv -3 -3 3\nv -3 3 3\nv 3 3 3\nv 3 -3 3\nf 1 2 3 4\nf 5 6 7 8\nf 9 10 11 12\n";
    let manifest = "name = \"coplanar\"\n[geometry]\nobj = \"c.obj\"\n[[mirrors]]\nname = \"m\"\npolygons = [1]\nreflectance = 0.9\nnormal_hint = [0, 0, 1]\n[view_region]\nmin = [-1, -1, 1]\nmax = [1, 1, 2]\n";
    let (_dir, p) = common::temp_scene(manifest, &[("c.obj", obj)]);
    let w = mirrorvis::World::load(&p, &common::no_cache()).unwrap();
    let m = &w.scene.mirrors[0];
    let behind = Rect3::new(m.rect.origin - m.plane.normal * 1.0, m.rect.u, m.rect.v);
    let q = RegionQuery {
        origins: Region::Rect(behind),
        target: m.rect,
        rays: 4_000,
        seed: 2,
        beyond: Some((m.plane, 0)),
        free_origins: false,
    };
    let vis = visible_from_region(&w, &q);
    assert!(!vis.hits.contains_key(&mirrorvis::ids::PolygonId(2)), "the coplanar wall was counted: {:?}", vis.hits);
    // Only the far wall is beyond the mirror (rays that pass beside it see the background).
    assert!(vis.hits.keys().all(|id| id.0 == 3) && vis.hits[&mirrorvis::ids::PolygonId(3)] > 1_000, "{:?}", vis.hits);
}
