//! The tracer against closed-form answers (the strongest ground truth): two facing mirrors
//! (unfolding), a 45° mirror, and a box seen through a door.

mod common;

use glam::{DVec3, Vec3};
use mirrorvis::geometry::Camera;
use mirrorvis::scene::generate::analytic::{mirror_45_tile, two_mirrors_expected};
use mirrorvis::tracer::{trace_frame, trace_path};

#[test]
fn two_mirrors_kth_bounce_sees_the_unfolded_strip() {
    let w = common::world("two-mirrors");
    let (width, length, segments) = (2.0f32, 4.0f32, 8u32);
    let max_depth = 16;
    let mut checked = 0;
    let mut by_bounces = std::collections::BTreeMap::new();
    for k in 0..400 {
        let angle = -1.45 + 2.9 * (k as f32 + 0.5) / 400.0; // radians from −z towards ±x
        let (dx, dz) = (angle.sin(), -angle.cos());
        let (x0, z0) = (0.13f32, 2.7f32);
        let (id, bounces, mirrors) = two_mirrors_expected(width, length, segments, x0, z0, dx, dz);
        if bounces > max_depth {
            continue;
        }
        // Skip rays that end within 1e-3 of a strip boundary (either strip is right there).
        let t_wall = if dx > 0.0 { (1.0 - x0) / dx } else { (-1.0 - x0) / dx };
        let zu = z0 + dz * t_wall;
        let frac = (zu.rem_euclid(length) / length * segments as f32).fract();
        if !(0.001..0.999).contains(&frac) {
            continue;
        }
        let mut layers = vec![0u32; max_depth as usize + 1];
        trace_path(&w, Vec3::new(x0, 1.0, z0), Vec3::new(dx, 0.0, dz), 0.0, max_depth, &mut layers);
        let mut expected = mirrors.clone();
        expected.push(id);
        expected.resize(max_depth as usize + 1, 0);
        assert_eq!(layers, expected, "angle {angle}: {bounces} bounces");
        *by_bounces.entry(bounces).or_insert(0) += 1;
        checked += 1;
    }
    assert!(checked > 300, "{checked}");
    // The sweep covers direct hits and many bounces.
    assert!(by_bounces.keys().any(|&b| b == 0) && by_bounces.keys().any(|&b| b >= 8), "{by_bounces:?}");
}

#[test]
fn two_mirrors_past_max_depth_returns_background_weighted() {
    let w = common::world("two-mirrors");
    // Straight down the axis: mirrors forever.
    let mut layers = vec![0u32; 4];
    let (c, rays) = trace_path(&w, Vec3::new(0.0, 1.0, 2.0), -Vec3::Z, 0.0, 3, &mut layers);
    assert_eq!(layers, [1, 2, 1, 2]);
    assert_eq!(rays, 4);
    // L = Σ (1−k)k^i D_i + k^4 B, with B = 0 and D ≥ 0: bounded by the direct diffuse sum.
    assert!(c.is_finite() && c.min_element() >= 0.0);
}

/// The expected layer-1 id of a mirror-45 pixel, from the closed form in f64.
fn mirror_45_expected(o: DVec3, d: DVec3) -> Option<(u32, f64)> {
    // Plane x + z = 0 with normal (1, 0, 1)/√2.
    let t = -(o.x + o.z) / (d.x + d.z);
    let p = o + d * t;
    let r = DVec3::new(-d.z, d.y, -d.x); // reflection of d about the plane
    if r.x <= 0.0 {
        return None;
    }
    let s = (5.0 - p.x) / r.x;
    let q = p + r * s;
    let id = mirror_45_tile(8, q.y as f32, q.z as f32)?;
    // Distance to the nearest tile edge, in tile units.
    let edge = |v: f64| {
        let f = ((v + 2.0) / 0.5).fract();
        f.min(1.0 - f)
    };
    Some((id, edge(q.y).min(edge(q.z))))
}

#[test]
fn mirror_45_reflects_the_wall_tile_in_closed_form() {
    let w = common::world("mirror-45");
    let cam = Camera {
        eye: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        vfov_deg: 40.0,
        width: 96,
        height: 96,
        near: w.scene.near,
    };
    let (frame, _) = trace_frame(&w, &cam, 2);
    let mut checked = 0;
    for y in 0..96 {
        for x in 0..96 {
            let p = (y * 96 + x) as usize;
            if frame.ids[0][p] != 1 {
                continue;
            }
            let r = cam.primary_ray(x, y);
            let Some((id, edge)) = mirror_45_expected(r.origin.as_dvec3(), r.dir.as_dvec3()) else { continue };
            if edge < 1e-3 {
                continue;
            }
            assert_eq!(frame.ids[1][p], id, "pixel {x},{y}");
            assert_eq!(frame.ids[2][p], 0, "the wall is not a mirror");
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn box_door_ray_through_the_door_hits_the_far_wall_tile() {
    let w = common::world("box-door");
    // From (2, 1, 1) straight through the door to z = 8: the far wall is tiled 8 × 6 from x = 4
    // going −x, y from 0; (2, 1) is tile column 4, row 2 (cell [2.0, 2.5) in x from the right).
    let mut layers = [0u32; 1];
    trace_path(&w, Vec3::new(2.2, 1.2, 1.0), Vec3::Z, 0.0, 0, &mut layers);
    let s = &w.scene;
    let far = layers[0];
    assert_ne!(far, 0);
    let pts: Vec<Vec3> = s.polygon_points(mirrorvis::ids::PolygonId(far)).collect();
    assert!(pts.iter().all(|p| (p.z - 8.0).abs() < 1e-5), "not the far wall: {pts:?}");
    let (minx, maxx) = pts.iter().fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.x), a.1.max(p.x)));
    let (miny, maxy) = pts.iter().fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.y), a.1.max(p.y)));
    assert!((minx..=maxx).contains(&2.2) && (miny..=maxy).contains(&1.2));
    // A ray into the divider (beside the door) hits room A's face of it.
    trace_path(&w, Vec3::new(0.7, 1.2, 1.0), Vec3::Z, 0.0, 0, &mut layers);
    assert_eq!(s.objects[s.polygon_object[(layers[0] - 1) as usize] as usize], "divider_a");
}
