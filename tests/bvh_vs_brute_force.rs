//! Differential test: the BVH's closest hits equal a brute-force intersection over every
//! triangle, on seeded random rays, for every bundled scene and both BVH kinds.

mod common;

use glam::Vec3;
use mirrorvis::bvh::{BvhKind, SceneBvh};
use mirrorvis::scene::NO_MIRROR;
use mirrorvis::util::Rng;
use mirrorvis::World;

fn random_dir(rng: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0));
        let l = v.length();
        if l > 0.05 && l <= 1.0 {
            return v / l;
        }
    }
}

fn check(world: &World, bvh: &SceneBvh, rays: usize, seed: u64) -> (usize, usize) {
    let b = world.scene.bounds;
    let mut rng = Rng::new(seed);
    let (mut agree, mut coplanar_ties) = (0, 0);
    for i in 0..rays {
        let o = b.min + (b.max - b.min) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        let d = random_dir(&mut rng);
        let fast = bvh.closest_hit(o, d, 0.0, f32::INFINITY, NO_MIRROR);
        let slow = bvh.closest_hit_brute_force(o, d, 0.0, f32::INFINITY, NO_MIRROR);
        match (fast, slow) {
            (None, None) => agree += 1,
            (Some(f), Some(s))
                if f.triangle == s.triangle || (f.polygon == s.polygon && (f.t - s.t).abs() <= 1e-5 * (1.0 + s.t)) =>
            {
                assert!((f.t - s.t).abs() <= 1e-5 * (1.0 + s.t), "ray {i}: t {} vs {}", f.t, s.t);
                agree += 1;
            }
            // Two different triangles at the same distance (coplanar overlaps): either is right.
            (Some(f), Some(s)) if (f.t - s.t).abs() <= 1e-5 * (1.0 + s.t) => {
                if std::env::var_os("MIRRORVIS_DEBUG_TIES").is_some() {
                    eprintln!("tie {}: {:?} vs {:?}", world.scene.name, f.polygon, s.polygon);
                }
                coplanar_ties += 1
            }
            (f, s) => panic!(
                "{} ({:?}) ray {i} from {o} dir {d}: bvh {f:?} vs brute force {s:?}",
                world.scene.name,
                bvh.kind()
            ),
        }
    }
    (agree, coplanar_ties)
}

#[test]
fn closest_hit_equals_brute_force_on_every_scene_and_kind() {
    for m in common::all_manifests() {
        let world = World::load(&m, &common::no_cache()).unwrap();
        // Brute force costs rays × triangles: fewer rays on the big scenes.
        let rays = (40_000_000 / world.bvh.triangle_count().max(1)).clamp(200, 2000);
        // CWBVH is offered for comparison only: on staircase2 it fails obvhs' own validation
        // (tree depth ≥ its fixed traversal stack of 32), so it is not tested there.
        let kinds: &[BvhKind] =
            if world.scene.name == "staircase2" { &[BvhKind::Bvh2] } else { &[BvhKind::Bvh2, BvhKind::Cwbvh] };
        for &kind in kinds {
            let bvh = SceneBvh::build(&world.scene, kind);
            let (agree, ties) = check(&world, &bvh, rays, 11);
            assert_eq!(agree + ties, rays);
            assert!(ties * 100 <= rays, "{}: too many ties {ties}", world.scene.name);
        }
    }
}

#[test]
fn cwbvh_finds_hits_nearer_than_its_box_epsilon() {
    // Rays starting 1e-5 in front of a wall (below obvhs' CWBVH 1e-4 box epsilon) must hit it.
    let w = common::world("box-door");
    let bvh = SceneBvh::build(&w.scene, BvhKind::Cwbvh);
    let d = Vec3::new(0.1, 0.05, -1.0).normalize();
    for gap in [1e-3f32, 1e-4, 3e-5, 1e-5] {
        let o = Vec3::new(2.0, 1.0, gap); // room A's z = 0 wall, looking at it
        let hit =
            bvh.closest_hit(o, d, 0.0, f32::INFINITY, NO_MIRROR).unwrap_or_else(|| panic!("near hit at {gap} missed"));
        assert!((hit.t * -d.z - gap).abs() < 1e-6, "gap {gap}: t {}", hit.t);
        let reference = w.bvh.closest_hit(o, d, 0.0, f32::INFINITY, NO_MIRROR).unwrap();
        assert_eq!(hit.polygon, reference.polygon);
    }
    // Nothing behind the origin is reported.
    let behind = bvh.closest_hit(Vec3::new(2.0, 1.0, 1e-5), -d, 0.0, f32::INFINITY, NO_MIRROR).unwrap();
    assert!(behind.t > 1.0, "{behind:?}");
}

#[test]
fn barycentrics_reconstruct_the_hit_point() {
    let w = common::world("paper-hall");
    let mut rng = Rng::new(5);
    let mut checked = 0;
    for _ in 0..500 {
        let o = Vec3::new(rng.range_f32(1.0, 47.0), rng.range_f32(0.5, 3.5), rng.range_f32(1.0, 31.0));
        let d = random_dir(&mut rng);
        if let Some(h) = w.bvh.closest_hit(o, d, 0.0, f32::INFINITY, NO_MIRROR) {
            let pts: Vec<Vec3> = w.scene.polygon_points(h.polygon).collect();
            let (a, b, c) = (pts[0], pts[h.fan as usize + 1], pts[h.fan as usize + 2]);
            let bary = w.bvh.barycentrics(&h, o + d * h.t);
            let p = a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y;
            assert!((p - (o + d * h.t)).length() < 1e-3, "{p} vs {}", o + d * h.t);
            // The shading-mesh lookup lands on the same point.
            let q = w.mesh.interpolate(&w.scene, h.polygon, h.fan, bary, &w.mesh.positions);
            assert!((q - p).length() < 1e-3, "{q} vs {p}");
            checked += 1;
        }
    }
    assert!(checked > 400);
}
