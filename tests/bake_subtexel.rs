//! The sub-texel case (issue 12): dense-sphere's 18,432 sphere polygons are each several times
//! smaller than a bake texel and about a pixel of a 320×240 frame. The paper preset's PVS drops
//! many of them (holes in the sphere, measured 4.2e-2 of the `sphere` view); the default
//! (`accurate`: clusters widened to their neighbourhoods) must not: at most one pixel per view.
//! That pixel (measured: one, `sphere` (164, 79)) is the silhouette pixel where the raster
//! covers sphere polygon 594 and the tracer's rays pass the limb (scenes/dense-sphere/
//! tolerances.toml): a ray-sampled PVS cannot see what no ray hits.

mod common;

use mirrorvis::bake::{bake_with, SourceChoice};
use mirrorvis::compare::id_differing_share;
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};

/// PVS pixel error (overlay against brute force, depth 1, 320×240) per named view.
fn pvs_pixel_errors(preset: Preset) -> Vec<(String, f64)> {
    let world = common::world("dense-sphere");
    let params = BakeParams::for_scene(preset, &world.scene);
    let (db, _) = bake_with(&world, &params, SourceChoice::Ray, false).unwrap();
    let runtime = PvsRuntime::new(&world.scene, db).unwrap();
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new().unwrap(), &world).unwrap(), Some(runtime));
    let mut out = Vec::new();
    for (name, view) in &world.scene.views {
        let camera = view.camera(320, 240, world.scene.near);
        let (brute, _) = walk.render(&camera, 1, FrameMode::Brute).unwrap();
        let (overlay, stats) = walk.render(&camera, 1, FrameMode::Overlay).unwrap();
        assert!(stats.fallback.is_none(), "{name}: the eye is in the view region");
        out.push((name.clone(), id_differing_share(&brute, &overlay)));
    }
    out
}

#[test]
fn paper_preset_misses_the_subtexel_sphere_and_the_default_does_not() {
    assert_eq!(Preset::default_for_cli(), Preset::Accurate, "the accurate preset is what a user gets");
    let paper = pvs_pixel_errors(Preset::Paper);
    let accurate = pvs_pixel_errors(Preset::Accurate);
    println!("paper {paper:?}\naccurate {accurate:?}");
    let sphere = |v: &[(String, f64)]| v.iter().find(|(n, _)| n == "sphere").unwrap().1;
    assert!(sphere(&paper) > 1e-2, "the paper preset should leave holes in the sphere: {paper:?}");
    let one_pixel = 1.0 / (320.0 * 240.0);
    for (name, e) in &accurate {
        assert!(*e <= one_pixel, "{name}: the accurate preset left {e:.2e} of the frame differing");
    }
    assert!(sphere(&accurate) * 1000.0 < sphere(&paper), "{accurate:?} against {paper:?}");
}
