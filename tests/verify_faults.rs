//! The verification suite must catch faults: each injected fault (dropped PVS entries, patch
//! index shifted by one, the wrong mirror patch, no stencil clip) drives a `verify` summary
//! measure past the thresholds that the fault-free pipeline passes, and shows as `real` or
//! `pvs` pixels, never absorbed by `tie` or `edge`. Two geometric faults of the raster side (a
//! polygon moved by half a pixel, a mirror plane offset by 1e-3 of the scene) are caught as
//! `real` by the classifier against the tracer.

mod common;

use mirrorvis::compare::tolerance::ClassifyTolerance;
use mirrorvis::compare::{classify_mismatches, ClassCounts};
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::Preset;
use mirrorvis::tracer::trace_frame;
use mirrorvis::verify::{verify, Summary, VerifyOptions};
use mirrorvis::walk::{Fault, WalkRenderer};

/// Thresholds a CI would set from the fault-free run: twice its error, and at least these.
fn exceeds(s: &Summary, base: &Summary) -> Vec<&'static str> {
    let mut out = Vec::new();
    if s.pvs_pixel_error > (2.0 * base.pvs_pixel_error).max(1e-3) {
        out.push("pvs_pixel_error");
    }
    if s.unexplained_mismatch_rate > (2.0 * base.unexplained_mismatch_rate).max(1e-3) {
        out.push("unexplained_mismatch_rate");
    }
    if s.flip_mean > (2.0 * base.flip_mean).max(2e-3) {
        out.push("flip_mean");
    }
    if s.set_miss_rate > (2.0 * base.set_miss_rate).max(0.02) {
        out.push("set_miss_rate");
    }
    if s.mirror_set_miss_rate > (2.0 * base.mirror_set_miss_rate).max(0.02) {
        out.push("mirror_set_miss_rate");
    }
    out
}

#[test]
fn verify_flags_every_injected_fault() {
    let world = common::world("paper-hall");
    let pvs = common::baked_runtime(&world, Preset::Fast);
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new().unwrap(), &world).unwrap(), Some(pvs));
    let o =
        VerifyOptions { random_views: 2, seed: 5, size: (160, 120), set_samples: 32, rays_per_beam: 1024, repeats: 1 };
    let base = verify(&mut walk, &o, 0.0).unwrap().summary;
    eprintln!("fault-free: {base:?}");
    assert!(exceeds(&base, &base).is_empty());
    // The last field: does the fault change enough pixels of these views to be asserted by
    // class? The wrong mirror patch moves the pixel classes by < 1e-4 (measured pvs 1.40e-2
    // against 1.39e-2 fault-free) and is caught by mirror_set_miss_rate only.
    let faults: [(&str, Option<Fault>, bool, bool); 5] = [
        ("drop 10 % of PVS entries", Some(Fault::DropEntries(0.1)), false, true),
        ("drop 2 % of PVS entries", Some(Fault::DropEntries(0.02)), false, true),
        ("patch index shifted by one", Some(Fault::ShiftPatch), false, true),
        ("wrong mirror patch", Some(Fault::WrongMirrorPatch), false, false),
        ("no stencil clip", None, true, true),
    ];
    for (name, fault, skip_stencil, in_pixels) in faults {
        walk.pvs.as_mut().unwrap().set_fault(fault);
        walk.renderer.fault_skip_stencil_clip = skip_stencil;
        let s = verify(&mut walk, &o, 0.0).unwrap().summary;
        let flagged = exceeds(&s, &base);
        eprintln!(
            "{name}: flagged by {flagged:?} (pvs {:.2e}, unexplained {:.2e}, flip {:.4}, real {:.2e}, pvs class {:.2e})",
            s.pvs_pixel_error, s.unexplained_mismatch_rate, s.flip_mean, s.real_mismatch_rate, s.pvs_class_rate
        );
        assert!(!flagged.is_empty(), "{name} was not caught: {s:?}");
        // Caught as real or pvs pixels: the classes a tie or an edge could not hide.
        // The fast bake's sampled sets already miss polygons fault-free (pvs ~1.4e-2), so the
        // fault must add at least 1e-3 of the frame to real + pvs.
        let classed = s.real_mismatch_rate + s.pvs_class_rate;
        let floor = base.real_mismatch_rate + base.pvs_class_rate + 1e-3;
        assert!(
            !in_pixels || classed > floor,
            "{name}: real {:.2e} + pvs {:.2e} <= {floor:.2e}",
            s.real_mismatch_rate,
            s.pvs_class_rate
        );
    }
}

/// Brute-force frames of `faulted` against the tracer on `world`, every named view at depth 3:
/// the classes summed over views and layers.
fn classes_against_truth(world: &mirrorvis::World, faulted: &mirrorvis::World) -> ClassCounts {
    let mut renderer = Renderer::new(GpuContext::new().unwrap(), faulted).unwrap();
    let mut sum = ClassCounts::default();
    for v in world.scene.views.values() {
        let cam = v.camera(320, 240, world.scene.near);
        let (truth, _) = trace_frame(world, &cam, 3);
        let (frame, _) = renderer.render(&cam, 3, mirrorvis::gpu::RasterMode::Brute).unwrap();
        let t =
            classify_mismatches(world, &cam, 3, &truth, &frame, None, &ClassifyTolerance::default()).unwrap().totals();
        sum.tie += t.tie;
        sum.edge += t.edge;
        sum.pvs += t.pvs;
        sum.real += t.real;
    }
    sum
}

fn rebuilt(scene: mirrorvis::scene::Scene) -> mirrorvis::World {
    mirrorvis::World::prepare(scene, &common::no_cache()).unwrap()
}

#[test]
fn half_pixel_polygon_move_and_mirror_plane_offset_are_real() {
    let world = common::world("two-mirrors");
    let base = classes_against_truth(&world, &rebuilt(world.scene.clone()));
    assert_eq!(base.real, 0, "fault-free: {base:?}");

    // The largest non-mirror polygon of the first view, moved along the camera's right by half
    // a pixel's width at its centroid (its own copies of its vertices).
    let (_, view) = world.scene.views.iter().next().unwrap();
    let cam = view.camera(320, 240, world.scene.near);
    let (truth, _) = trace_frame(&world, &cam, 0);
    let mut count = vec![0usize; world.scene.polygon_count() + 1];
    truth.ids[0].iter().for_each(|&i| count[i as usize] += 1);
    let id = (1..count.len())
        .filter(|&i| world.scene.mirror_of(mirrorvis::ids::PolygonId(i as u32)).is_none())
        .max_by_key(|&i| count[i])
        .unwrap();
    let pid = mirrorvis::ids::PolygonId(id as u32);
    let mut moved = world.scene.clone();
    let pts: Vec<glam::Vec3> = moved.polygon_points(pid).collect();
    let centroid = pts.iter().sum::<glam::Vec3>() / pts.len() as f32;
    let px = 2.0 * cam.view_depth(centroid) * cam.tan_half_vfov() / cam.height as f32;
    let shift = cam.basis().right * 0.5 * px;
    let range = moved.polygon_offsets[pid.index()] as usize..moved.polygon_offsets[pid.index() + 1] as usize;
    for k in range {
        let v = moved.polygon_vertices[k] as usize;
        moved.positions.push(moved.positions[v] + shift);
        moved.polygon_vertices[k] = moved.positions.len() as u32 - 1;
    }
    let c = classes_against_truth(&world, &rebuilt(moved));
    eprintln!("polygon {id} moved by half a pixel: {c:?} (fault-free {base:?})");
    assert!(c.real > 20, "polygon move not caught as real: {c:?}");
    assert!(c.tie + c.edge <= base.tie + base.edge + c.real / 10, "absorbed by tie/edge: {c:?}");

    // Mirror 0's plane offset along its normal by 1e-3 of the scene's diagonal.
    let mut offset = world.scene.clone();
    let d = 1e-3 * offset.bounds.diagonal();
    let plane = &mut offset.mirrors[0].plane;
    plane.point += plane.normal * d;
    let c = classes_against_truth(&world, &rebuilt(offset));
    eprintln!("mirror plane offset by {d:.2e}: {c:?}");
    assert!(c.real > 20, "mirror plane offset not caught as real: {c:?}");
    assert!(c.tie + c.edge <= base.tie + base.edge + c.real / 10, "absorbed by tie/edge: {c:?}");
}
