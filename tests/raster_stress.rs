//! Numerical stress of the raster path against the tracer: the same scene translated far from
//! the origin and scaled, an eye very close to a mirror plane, grazing views of a mirror.
//! Cases that pass are asserted; the measured rates of all are printed (ARCHITECTURE.md keeps
//! the table).

mod common;

use glam::Vec3;
use mirrorvis::compare::compare_frames;
use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::tracer::trace_frame;
use mirrorvis::World;

fn renderer(world: &World) -> Renderer {
    let ctx = GpuContext::all(wgpu::Backends::VULKAN | wgpu::Backends::GL)
        .into_iter()
        .find_map(|c| c.ok())
        .expect("no GPU adapter: install mesa-vulkan-drivers (see .ci/run)");
    Renderer::new(ctx, world).unwrap()
}

/// Adds a row; a case that must pass stays within 1e-4 unexplained and FLIP 0.02.
fn record(rows: &mut Vec<String>, label: String, (unexplained, flip): (f64, f64), must_pass: bool) {
    rows.push(format!("{label}: unexplained {unexplained:.2e}, FLIP {flip:.4}"));
    if must_pass {
        assert!(unexplained <= 1e-4 && flip <= 0.02, "{}", rows.last().unwrap());
    }
}

/// (worst unexplained rate over layers, FLIP mean) of brute raster vs tracer.
fn error(world: &World, r: &mut Renderer, cam: &Camera, depth: u32) -> (f64, f64) {
    let (reference, _) = trace_frame(world, cam, depth);
    let (frame, _) = r.render(cam, depth, RasterMode::Brute).unwrap();
    let c = compare_frames(&reference, &frame).unwrap();
    (c.max_unexplained_rate(), c.flip_mean)
}

#[test]
fn translated_and_scaled_scenes() {
    let mut rows = Vec::new();
    for (scale, translate, must_pass) in
        [(1.0, 0.0, true), (1e-2, 0.0, true), (1e3, 0.0, true), (1.0, 1e3, true), (1.0, 1e5, false)]
    {
        let (_d, w) = common::transformed("two-mirrors", scale, translate);
        let mut r = renderer(&w);
        let v = &w.scene.views["oblique"];
        let cam = v.camera(320, 240, w.scene.near);
        record(
            &mut rows,
            format!("two-mirrors scale {scale:e} translate {translate:e}"),
            error(&w, &mut r, &cam, 3),
            must_pass,
        );
    }
    println!("{}", rows.join("\n"));
}

#[test]
fn eye_close_to_the_mirror_plane() {
    let w = common::world("mirror-45");
    let mut r = renderer(&w);
    let n = Vec3::new(1.0, 0.0, 1.0).normalize();
    let mut rows = Vec::new();
    for (d, must_pass) in [(1e-1f32, true), (1e-2, true), (1e-3, true), (1e-4, true)] {
        // In front of the mirror's centre, looking along the mirror at 30° to its plane.
        let eye = Vec3::new(0.0, 0.3, 0.0) + n * d;
        let along = Vec3::new(1.0, 0.0, -1.0).normalize();
        let target = eye + along * 3f32.sqrt() - n;
        let cam = Camera {
            eye,
            target,
            up: Vec3::Y,
            vfov_deg: 60.0,
            width: 320,
            height: 240,
            near: w.scene.near.min(d * 0.5),
        };
        record(&mut rows, format!("mirror-45 eye {d:e} from the plane"), error(&w, &mut r, &cam, 2), must_pass);
    }
    println!("{}", rows.join("\n"));
}

#[test]
fn grazing_views_of_the_floor_mirror() {
    let w = common::world("paper-hall");
    let mut r = renderer(&w);
    let mut rows = Vec::new();
    for (height, must_pass) in [(1.0f32, true), (0.2, true), (0.05, true), (0.01, true)] {
        // Standing at the floor mirror's edge, looking across it towards the wall mirror.
        let eye = Vec3::new(24.0, height, 12.0);
        let target = Vec3::new(24.0, height * 0.5, 0.0);
        let cam = Camera { eye, target, up: Vec3::Y, vfov_deg: 50.0, width: 320, height: 240, near: w.scene.near };
        record(
            &mut rows,
            format!("paper-hall grazing, eye {height} m above the floor mirror"),
            error(&w, &mut r, &cam, 3),
            must_pass,
        );
    }
    println!("{}", rows.join("\n"));
}
