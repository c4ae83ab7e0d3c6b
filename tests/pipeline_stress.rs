//! Numerical stress of the whole pipeline (bake → overlay) against brute force and the tracer:
//! the same scene translated (1e2 … 1e6) and scaled (1e-3 … 1e4), eyes inside a mirror's front
//! half-box and close to its plane, a 45° mirror, five mirrors. Each case prints the PVS pixel
//! error (overlay vs brute) and the total unexplained ID mismatch (overlay vs tracer); the cases
//! marked as passing are asserted, the table of all is in ARCHITECTURE.md.

mod common;

use glam::Vec3;
use mirrorvis::compare::{compare_frames, id_differing_share};
use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::Preset;
use mirrorvis::tracer::trace_frame;
use mirrorvis::walk::{FrameMode, WalkRenderer};
use mirrorvis::World;

/// (PVS pixel error, total worst unexplained rate, fallback?) for each camera; every camera
/// must see a reflection (else the case would test nothing).
fn measure(world: &World, cameras: &[Camera]) -> Vec<(f64, f64, bool)> {
    let pvs = common::baked_runtime(world, Preset::Fast);
    let mut walk = WalkRenderer::new(world, Renderer::new(GpuContext::new().unwrap(), world).unwrap(), Some(pvs));
    cameras
        .iter()
        .map(|cam| {
            let (truth, _) = trace_frame(world, cam, 1);
            let (brute, _) = walk.render(cam, 1, FrameMode::Brute).unwrap();
            let (overlay, s) = walk.render(cam, 1, FrameMode::Overlay).unwrap();
            let reflected = truth.ids[1].iter().filter(|&&id| id != 0).count() as f64 / truth.ids[1].len() as f64;
            assert!(
                reflected > 0.02,
                "camera {} sees a reflection in only {:.1} % of the frame",
                cam.eye,
                reflected * 100.0
            );
            (
                id_differing_share(&brute, &overlay),
                compare_frames(&truth, &overlay).unwrap().max_unexplained_rate(),
                s.fallback.is_some(),
            )
        })
        .collect()
}

fn report(rows: &[(String, (f64, f64, bool), bool)]) {
    for (name, (pvs, total, fallback), must) in rows {
        println!(
            "{name:<48} PVS pixel error {pvs:.2e}  total unexplained {total:.2e}{}{}",
            if *fallback { "  (frustum fallback)" } else { "" },
            if *must { "" } else { "  [not asserted]" }
        );
    }
    for (name, (pvs, total, fallback), must) in rows {
        if *must {
            assert!(!fallback && *pvs <= 5e-3 && *total <= 5e-3, "{name}: PVS {pvs:.2e}, total {total:.2e}");
        }
    }
}

#[test]
fn translated_and_scaled() {
    let mut rows = Vec::new();
    for (scale, translate, must) in [
        (1.0, 0.0, true),
        (1.0, 1e2, true),
        (1.0, 1e3, true),
        (1.0, 1e4, true),
        (1.0, 1e5, true),
        (1e-3, 0.0, true),
        (1e-1, 0.0, true),
        (1e2, 0.0, true),
        (1e4, 0.0, true),
    ] {
        let (_d, w) = common::transformed("two-mirrors", scale, translate);
        let cam = w.scene.views["oblique"].camera(160, 120, w.scene.near);
        rows.push((format!("two-mirrors scale {scale:e} translate {translate:e}"), measure(&w, &[cam])[0], must));
    }
    report(&rows);
    // At 1e6 f32 resolves 0.0625 there: two-mirrors' 4.9 m extent keeps 78 steps, under the
    // 128 the precision check asks (it measured 3.7e-2 unexplained): refused, for that reason.
    let text = std::fs::read_to_string(common::manifest("two-mirrors")).unwrap();
    let text = text.replacen("[geometry]\n", "[geometry]\ntranslate = [1e6, 1e6, 1e6]\n", 1);
    let (_d, p) = common::temp_scene(&text, &[]);
    let e = mirrorvis::World::load(&p, &common::no_cache()).err().expect("refused").to_string();
    assert!(e.contains("float precision") && e.contains("geometry.scale/translate"), "{e}");
}

#[test]
fn eyes_in_the_front_half_box_near_the_plane_and_other_mirror_layouts() {
    let mut rows = Vec::new();
    // two-mirrors: mirror a at z = 0; its front half-box reaches ~1 m out. Eyes at the region's
    // near edge (0.5 m) and looking back at the mirror at a grazing 20°.
    let w = common::world("two-mirrors");
    let near = w.scene.near;
    let cams: Vec<Camera> = [
        (Vec3::new(0.0, 1.0, 0.5), Vec3::new(0.2, 1.0, 0.0)),
        (Vec3::new(-0.7, 0.6, 0.5), Vec3::new(0.6, 1.2, 0.0)),
        (Vec3::new(0.6, 1.4, 0.5), Vec3::new(-2.0, 1.2, 0.0)),
    ]
    .iter()
    .map(|&(eye, target)| Camera { eye, target, up: Vec3::Y, vfov_deg: 70.0, width: 160, height: 120, near })
    .collect();
    for (k, r) in measure(&w, &cams).into_iter().enumerate() {
        rows.push((format!("two-mirrors eye in front half-box #{k}"), r, true));
    }
    let w = common::world("mirror-45");
    let cam = w.scene.views["front"].camera(160, 120, w.scene.near);
    rows.push(("mirror-45 (45° mirror)".into(), measure(&w, &[cam])[0], true));
    let w = common::world("CornellBox-Mirror");
    let cam = w.scene.views["inside"].camera(160, 120, w.scene.near);
    rows.push(("CornellBox-Mirror inside (5 mirrors)".into(), measure(&w, &[cam])[0], true));
    report(&rows);
}

/// box-door's room A with one mirror quad added by the manifest, turned `deg` about the
/// vertical and centred at (2, 1.5, z).
fn tilted_mirror(deg: f32, z: f32) -> (tempfile::TempDir, World, Vec3, Vec3, Vec3) {
    let (s, c) = deg.to_radians().sin_cos();
    let centre = Vec3::new(2.0, 1.5, z);
    let u = Vec3::new(c, 0.0, s) * 0.5;
    let v = Vec3::Y * 0.5;
    let corners = [centre - u - v, centre + u - v, centre + u + v, centre - u + v];
    let quad: Vec<String> = corners.iter().map(|p| format!("[{}, {}, {}]", p.x, p.y, p.z)).collect();
    let text = std::fs::read_to_string(common::manifest("box-door")).unwrap();
    let text = text.replacen(
        "[[lights]]",
        &format!("[[mirrors]]\nname = \"tilted\"\nreflectance = 0.8\nquad = [{}]\n\n[[lights]]", quad.join(", ")),
        1,
    );
    let (dir, p) = common::temp_scene(&text, &[]);
    let w = World::load(&p, &common::no_cache()).unwrap();
    let normal = w.scene.mirrors[0].plane.normal;
    (dir, w, centre, u.normalize(), normal)
}

#[test]
fn mirrors_at_arbitrary_angles_crossing_a_wall_and_eyes_on_the_plane() {
    let mut rows = Vec::new();
    let look = |w: &World, eye: Vec3, target: Vec3| Camera {
        eye,
        target,
        up: Vec3::Y,
        vfov_deg: 70.0,
        width: 160,
        height: 120,
        near: w.scene.near,
    };
    for deg in [0.0f32, 20.0, 45.0, 70.0, 85.0] {
        let (_d, w, centre, u, n) = tilted_mirror(deg, 1.6);
        // In front of the mirror, 1.4 m out and a little off its axis.
        let cam = look(&w, centre + n * 1.4 + u * 0.2 + Vec3::Y * 0.1, centre);
        rows.push((format!("box-door mirror turned {deg}°"), measure(&w, &[cam])[0], true));
    }
    // Turned 60° and centred 0.3 m from the wall z = 0: the wall crosses the mirror's plane
    // (and the mirror pokes into it).
    let (_d, w, centre, _, _) = tilted_mirror(60.0, 0.3);
    let cam = look(&w, Vec3::new(2.2, 1.4, 3.0), centre);
    rows.push(("box-door mirror crossing a wall".into(), measure(&w, &[cam])[0], true));
    // Eyes 1e-2 and 1e-3 in front of the mirror plane, looking along it at a grazing angle.
    let (_d, w, centre, u, n) = tilted_mirror(30.0, 1.6);
    let cams: Vec<Camera> =
        [1e-2f32, 1e-3].iter().map(|&d| look(&w, centre + u * 0.3 + n * d, centre - u * 2.0 + n * 0.3)).collect();
    for (d, r) in [1e-2, 1e-3].iter().zip(measure(&w, &cams)) {
        rows.push((format!("eye {d:e} from the mirror plane, grazing"), r, true));
    }
    report(&rows);
}
