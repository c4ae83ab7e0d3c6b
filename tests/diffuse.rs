//! The precomputed diffuse component: shadows from the BVH, the Lambert model, and the cache.

mod common;

use glam::Vec3;
use mirrorvis::ids::PolygonId;
use mirrorvis::{PrepareOptions, World};

#[test]
fn second_prepare_reads_the_cache_and_gets_identical_values() {
    let dir = tempfile::tempdir().unwrap();
    let opts = PrepareOptions { cache_dir: Some(dir.path().to_path_buf()), ..Default::default() };
    let a = World::load(&common::manifest("box-door"), &opts).unwrap();
    assert!(!a.prepare.diffuse_cached);
    let b = World::load(&common::manifest("box-door"), &opts).unwrap();
    assert!(b.prepare.diffuse_cached);
    assert_eq!(a.vertex_diffuse, b.vertex_diffuse);
    // A corrupted entry is recomputed, not trusted.
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let p = e.unwrap().path();
        let mut bytes = std::fs::read(&p).unwrap();
        let n = bytes.len();
        bytes[n / 2] ^= 0xff;
        std::fs::write(&p, bytes).unwrap();
    }
    let c = World::load(&common::manifest("box-door"), &opts).unwrap();
    assert!(!c.prepare.diffuse_cached);
    assert_eq!(a.vertex_diffuse, c.vertex_diffuse);
}

#[test]
fn diffuse_matches_lambert_and_shadows() {
    // box-door: a floor vertex of room A near (0.5, 0, 1).
    let w = World::load(&common::manifest("box-door"), &common::no_cache()).unwrap();
    let s = &w.scene;
    let floor = PolygonId(1);
    let albedo = s.materials[s.polygon_material[floor.index()] as usize].albedo;
    let (v, _) = w
        .mesh
        .positions
        .iter()
        .enumerate()
        .filter(|(i, _)| w.mesh.vertex_polygon[*i] == floor)
        .min_by(|a, b| (a.1.distance(Vec3::new(0.5, 0.0, 1.0))).total_cmp(&b.1.distance(Vec3::new(0.5, 0.0, 1.0))))
        .unwrap();
    let p = w.mesh.positions[v];
    let mut e = s.shading.ambient;
    // Light 1 is in room A (visible); light 2 in room B, behind the divider for most of A.
    let l = s.lights[0];
    let d = l.position - p;
    e += l.intensity * (d.normalize().dot(Vec3::Y)).max(0.0) / d.length_squared();
    let l2 = s.lights[1];
    let to2 = l2.position - p;
    let blocked = w.bvh.occluded(p + Vec3::Y * 1e-4, to2.normalize(), 1e-4, to2.length() - 1e-4, floor);
    assert!(blocked, "room B's light should be hidden from {p}");
    let expected = albedo * e;
    assert!((w.vertex_diffuse[v] - expected).length() < 1e-5, "{} vs {expected}", w.vertex_diffuse[v]);
}
