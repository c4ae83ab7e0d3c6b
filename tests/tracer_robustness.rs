//! Numerical stress for the tracer's mirror bounces: grazing incidence, geometry touching the
//! mirror, small and large scene scales, and coordinates far from the origin. Each family
//! records where the error starts to grow (see ARCHITECTURE.md, "Numerical limits").

mod common;

use glam::{DVec3, Vec3};
use mirrorvis::geometry::Camera;
use mirrorvis::ids::PolygonId;
use mirrorvis::tracer::{trace_frame, trace_path};
use mirrorvis::World;

/// A 200 × 200 floor mirror (polygon 1), a target wall at z = 50 tiled 1 × 1 over
/// x ∈ [−10, 10], y ∈ [0, 10] (polygons 2..=201, row-major from y = 0), and a 1 cm high strip
/// standing on the mirror at z = 30 (polygon 202) that touches the mirror plane.
fn grazing_obj() -> String {
    let mut s = String::from("o mirror\nv -100 0 -100\nv -100 0 100\nv 100 0 100\nv 100 0 -100\nf 1 2 3 4\no wall\n");
    let mut n = 4;
    for j in 0..10 {
        for i in 0..20 {
            let (x, y) = (-10 + i, j);
            s += &format!(
                "v {x} {y} 50\nv {} {y} 50\nv {} {} 50\nv {x} {} 50\nf {} {} {} {}\n",
                x + 1,
                x + 1,
                y + 1,
                y + 1,
                n + 1,
                n + 2,
                n + 3,
                n + 4
            );
            n += 4;
        }
    }
    s += &format!(
        "o strip\nv -10 0 30\nv 10 0 30\nv 10 0.01 30\nv -10 0.01 30\nf {} {} {} {}\n",
        n + 1,
        n + 2,
        n + 3,
        n + 4
    );
    s
}

fn grazing_world(scale: f32, translate: [f32; 3]) -> (tempfile::TempDir, World) {
    let manifest = format!(
        "name = \"grazing\"\n[geometry]\nobj = \"g.obj\"\nscale = {scale}\ntranslate = [{}, {}, {}]\n[[mirrors]]\nname = \"floor\"\nobject = \"mirror\"\nreflectance = 0.5\nnormal_hint = [0, 1, 0]\n[shading]\nsubdivision = 1000\n",
        translate[0], translate[1], translate[2]
    );
    let (dir, p) = common::temp_scene(&manifest, &[("g.obj", &grazing_obj())]);
    let w = World::load(&p, &common::no_cache()).unwrap();
    (dir, w)
}

/// Share of grazing rays (angles from 0.05° to 30°) whose bounce hits the expected wall tile.
fn grazing_failure_rate(scale: f32, translate: [f32; 3]) -> f64 {
    let (_d, w) = grazing_world(scale, translate);
    let t = DVec3::from_array(translate.map(|v| v as f64));
    let mut failures = 0;
    let n = 300;
    for k in 0..n {
        let deg = 0.05 + 29.95 * (k as f64 / (n - 1) as f64).powi(2);
        let tan = deg.to_radians().tan();
        // Hit the mirror at z = 20 with x = 0.37; the reflection reaches z = 50 at y = 30·tan.
        let y_wall = 30.0 * tan;
        if y_wall >= 9.9 || (y_wall.fract() < 1e-3 || y_wall.fract() > 1.0 - 1e-3) {
            continue;
        }
        let o = DVec3::new(0.37, 20.0 * tan, 0.0);
        let d = DVec3::new(0.0, -tan, 1.0).normalize();
        let mut layers = [0u32; 3];
        let origin = (o * scale as f64 + t).as_vec3();
        trace_path(&w, origin, d.as_vec3(), 0.0, 2, &mut layers);
        // The reflection passes the 1 cm strip at z = 30 at height 10·tan.
        let y_strip = 10.0 * tan;
        if (y_strip - 0.01).abs() < 1e-4 {
            continue;
        }
        let tile = if y_strip < 0.01 { 202 } else { 2 + (y_wall.floor() as u32) * 20 + 10 };
        if layers != [1, tile, 0] {
            failures += 1;
        }
    }
    failures as f64 / n as f64
}

#[test]
fn grazing_reflections_hit_the_expected_tile_at_sane_scales() {
    for (scale, translate) in [(1.0, [0.0; 3]), (1e-2, [0.0; 3]), (1e3, [0.0; 3]), (1.0, [1e3, 1e3, 1e3])] {
        let rate = grazing_failure_rate(scale, translate);
        assert_eq!(rate, 0.0, "scale {scale}, translate {translate:?}: {rate}");
    }
}

#[test]
fn grazing_far_from_the_origin_degrades_gracefully() {
    // At 1e5 the f32 spacing is ~0.008 scene units: the hit point on the mirror moves by that
    // much and the most grazing rays land on a neighbouring tile. Measured: < 5 % of the sweep.
    let rate = grazing_failure_rate(1.0, [1e5, 0.0, 1e5]);
    assert!(rate < 0.05, "{rate}");
}

#[test]
fn reflected_ray_does_not_rehit_its_mirror_or_skip_touching_geometry() {
    for (scale, translate) in [(1.0, [0.0; 3]), (1e-2, [0.0; 3]), (1e3, [0.0; 3]), (1.0, [1e3, 0.0, 1e3])] {
        let (_d, w) = grazing_world(scale, translate);
        let t = Vec3::from_array(translate);
        // Hit the mirror 2 mm before the strip at 45°: the reflection must hit the 1 cm strip.
        let hit = Vec3::new(0.0, 0.0, 29.998);
        let d = Vec3::new(0.0, -1.0, 1.0).normalize();
        let o = hit - d * 5.0;
        let mut layers = [0u32; 2];
        trace_path(&w, o * scale + t, d, 0.0, 1, &mut layers);
        assert_eq!(layers, [1, 202], "scale {scale} translate {translate:?}");
        // A ray leaving the mirror almost along it never re-hits the mirror.
        let d = Vec3::new(0.3, -1e-3, 1.0).normalize();
        let o = Vec3::new(0.0, 1e-3 * 10.0, -10.0) / 1.044;
        trace_path(&w, o * scale + t, d, 0.0, 1, &mut layers);
        assert_eq!(layers[0], 1);
        assert_ne!(layers[1], 1, "re-hit its own mirror");
    }
}

/// Mismatch rate of mirror-45's layer 1 against its closed form, for the scene scaled and
/// translated.
fn mirror_45_mismatch(scale: f32, translate: [f32; 3]) -> f64 {
    let manifest = format!(
        "name = \"m45\"\n[geometry]\ngenerator = \"mirror-45\"\nscale = {scale}\ntranslate = [{}, {}, {}]\n[[mirrors]]\nname = \"m\"\nobject = \"mirror\"\nreflectance = 0.9\n",
        translate[0], translate[1], translate[2]
    );
    let (_d, p) = common::temp_scene(&manifest, &[]);
    let w = World::load(&p, &common::no_cache()).unwrap();
    let t = Vec3::from_array(translate);
    let cam = Camera {
        eye: Vec3::new(0.0, 0.0, 4.0) * scale + t,
        target: t,
        up: Vec3::Y,
        vfov_deg: 40.0,
        width: 64,
        height: 64,
        near: w.scene.near,
    };
    let (frame, _) = trace_frame(&w, &cam, 1);
    let (mut total, mut bad) = (0, 0);
    for y in 0..64 {
        for x in 0..64 {
            // Closed form in unscaled local coordinates, in f64.
            let ndc = mirrorvis::geometry::pixel_center_ndc(x, y, 64, 64);
            let th = (20f64).to_radians().tan();
            let d = DVec3::new(ndc.x as f64 * th, ndc.y as f64 * th, -1.0).normalize();
            let o = DVec3::new(0.0, 0.0, 4.0);
            let tt = -(o.x + o.z) / (d.x + d.z);
            let p = o + d * tt;
            if p.y.abs() > 0.999 || (p.x * 2f64.sqrt()).abs() > 0.999 {
                continue; // not clearly on the mirror
            }
            let r = DVec3::new(-d.z, d.y, -d.x);
            let q = p + r * ((5.0 - p.x) / r.x);
            let Some(id) = mirrorvis::scene::generate::analytic::mirror_45_tile(8, q.y as f32, q.z as f32) else {
                continue;
            };
            let edge = |v: f64| {
                let f = ((v + 2.0) / 0.5).fract();
                f.min(1.0 - f)
            };
            if edge(q.y).min(edge(q.z)) < 0.02 {
                continue;
            }
            total += 1;
            let pix = (y * 64 + x) as usize;
            if frame.ids[0][pix] != 1 || frame.ids[1][pix] != id {
                bad += 1;
            }
        }
    }
    assert!(total > 500);
    bad as f64 / total as f64
}

#[test]
fn mirror_45_is_exact_across_scales_and_offsets() {
    for (scale, translate) in
        [(1.0, [0.0; 3]), (1e-2, [0.0; 3]), (1e3, [0.0; 3]), (1.0, [1e3, -1e3, 1e3]), (1.0, [1e5, 1e5, 1e5])]
    {
        let rate = mirror_45_mismatch(scale, translate);
        assert_eq!(rate, 0.0, "scale {scale}, translate {translate:?}");
    }
}

#[test]
fn rays_through_shared_edges_do_not_leak() {
    // The mirror-45 quad's diagonal passes through the origin: a ray aimed exactly at it must hit.
    let w = common::world("mirror-45");
    let mut layers = [0u32; 2];
    trace_path(&w, Vec3::new(0.0, 0.0, 4.0), -Vec3::Z, 0.0, 1, &mut layers);
    assert_eq!(layers[0], 1);
    let r = std::f32::consts::FRAC_1_SQRT_2;
    trace_path(&w, Vec3::new(3.0 * r, 0.0, 3.0 * r), -Vec3::new(r, 0.0, r), 0.0, 0, &mut layers);
    assert_eq!(layers[0], 1);
}

#[test]
fn mirror_back_side_does_not_reflect() {
    let w = common::world("mirror-45");
    // From behind the mirror (the −x −z side) the mirror is plain diffuse: one layer only.
    let mut layers = [0u32; 2];
    trace_path(&w, Vec3::new(-3.0, 0.2, -3.0), Vec3::new(1.0, 0.0, 1.0).normalize(), 0.0, 1, &mut layers);
    assert_eq!(layers, [1, 0]);
    assert_eq!(w.scene.mirror_of(PolygonId(1)), Some(0));
}
