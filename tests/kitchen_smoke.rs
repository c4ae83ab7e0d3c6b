//! The scale case, bounded (issue 12): the 1,050,941-triangle kitchen loads, prepares (BVH,
//! diffuse, orientation repair), bakes with the fast preset from rays, and draws an overlay frame
//! that agrees with brute force except where the PVS lacks a polygon. The full figures (paper and
//! accurate presets, stage costs) come from `mirrorvis verify` and examples/scale_report.

mod common;

use mirrorvis::bake::{bake_with, SourceChoice};
use mirrorvis::compare::id_differing_share;
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::verify::occlusion::judge_occlusion;
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};

#[test]
fn kitchen_bakes_and_draws_overlay_frames_at_a_million_triangles() {
    let world = common::world("kitchen");
    assert_eq!(world.scene.polygon_count(), 1_050_941);
    assert!(world.prepare.closed_polygons > 0, "the two-sided kitchen gets a free-space test");
    let mut params = BakeParams::for_scene(Preset::Fast, &world.scene);
    params.cells = [2, 1, 2];
    params.cluster_polygons = 16;
    let (db, report) = bake_with(&world, &params, SourceChoice::Ray, false).unwrap();
    assert_eq!(report.cells, 4);
    assert!(report.samples > 0 && report.mirrors_seen == vec!["floor".to_string()], "{report:?}");
    let runtime = PvsRuntime::new(&world.scene, db).unwrap();
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new().unwrap(), &world).unwrap(), Some(runtime));
    let camera = world.scene.views["default"].camera(160, 90, world.scene.near);
    let (brute, brute_stats) = walk.render(&camera, 1, FrameMode::Brute).unwrap();
    let (overlay, stats) = walk.render(&camera, 1, FrameMode::Overlay).unwrap();
    assert!(stats.fallback.is_none());
    assert!(
        stats.polygons_drawn < brute_stats.polygons_drawn,
        "{} of {}",
        stats.polygons_drawn,
        brute_stats.polygons_drawn
    );
    // Measured 2.2e-2 at 160×90 with this small bake (fast preset: 4 px per patch, 16 eye
    // points, 4 cells); the paper preset's worst view is 1.1e-1 at 320×240 (benches/README.md,
    // "Accurate PVS"). Twice the measured value: a frame that lost the furniture fails.
    let e = id_differing_share(&brute, &overlay);
    assert!(e <= 4.4e-2, "PVS pixel error {e:.2e}");
    // Occlusion culling at a million triangles, inside the overlay and alone: a steady history
    // (the third frame at the camera), no visible polygon dropped, and fewer triangles drawn —
    // most of the kitchen's cover no pixel centre at this size and are left out.
    walk.renderer.occlusion_min_triangles_per_pixel = 0.0;
    for (mode, without) in
        [(FrameMode::OverlayOcclusion, FrameMode::Overlay), (FrameMode::Occlusion, FrameMode::Frustum)]
    {
        let (reference, plain) = walk.render(&camera, 1, without).unwrap();
        walk.render(&camera, 1, mode).unwrap();
        walk.render(&camera, 1, mode).unwrap();
        let (occluded, s) = walk.render(&camera, 1, mode).unwrap();
        let j = judge_occlusion(&world, &walk.renderer, &reference, &occluded).unwrap();
        assert_eq!(j.false_cull_rate, 0.0, "{mode}: {j:?}");
        assert!(j.tie_rate < 1e-2, "{mode}: {j:?}");
        assert!(
            s.triangles_submitted < plain.triangles_submitted / 2,
            "{mode}: {} against {}",
            s.triangles_submitted,
            plain.triangles_submitted
        );
    }
}
