//! The sub-texel case (issue 12): dense-sphere's 18,432 sphere polygons are each several times
//! smaller than a bake texel and about a pixel of a 320×240 frame. The paper preset's PVS drops
//! many of them (holes in the sphere, measured 4.2e-2 of the `sphere` view); the default
//! (`accurate`: clusters widened to their neighbourhoods) must not: at most one pixel per view.
//! That pixel (measured: one, `sphere` (164, 79)) is the silhouette pixel where the raster
//! covers sphere polygon 594 and the tracer's rays pass the limb (scenes/dense-sphere/
//! tolerances.toml): a ray-sampled PVS cannot see what no ray hits.

mod common;

use mirrorvis::compare::id_differing_share;
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::Preset;
use mirrorvis::walk::{FrameMode, WalkRenderer};

/// PVS pixel error (overlay against brute force, depth 1, 320×240) per named view.
fn pvs_pixel_errors(preset: Preset) -> Vec<(String, f64)> {
    let world = common::world("dense-sphere");
    let runtime = common::baked_runtime(&world, preset);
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
    // The walkthrough draws whole clusters (128 triangles), which already fills most of the paper
    // granularity's holes (above 1e-2 when sets were drawn polygon by polygon; 2.0e-3 since).
    assert!(sphere(&paper) > 1e-3, "the paper preset should leave holes in the sphere: {paper:?}");
    let one_pixel = 1.0 / (320.0 * 240.0);
    for (name, e) in &accurate {
        assert!(*e <= one_pixel, "{name}: the accurate preset left {e:.2e} of the frame differing");
    }
    assert!(sphere(&accurate) * 1000.0 < sphere(&paper), "{accurate:?} against {paper:?}");
}

/// Sub-texel refinement (`refine_rays`, src/bake/refine.rs) on one face-sized image of the
/// sphere: 32 × 32 texels, each spanning several sphere polygons. Its k × k rays in every
/// discontinuity texel are the pixel centres of a k-times finer image, so what it adds must be
/// what that finer image sees (nothing invented), and on a mesh whose every texel is a
/// discontinuity it must recover nearly all the polygons the coarse image misses (measured:
/// all 498 of 498, none invented).
#[test]
fn refinement_adds_the_polygons_a_finer_image_sees_and_nothing_else() {
    use mirrorvis::bake::refine::refine;
    use mirrorvis::bake::source::{IdSource, RayIdSource};
    use mirrorvis::geometry::{OffAxisFrustum, Rect3};
    use mirrorvis::pvs::mirrors::MirrorLayout;
    use std::collections::BTreeSet;

    let world = common::world("dense-sphere");
    let b = &world.scene.bake;
    let layout = MirrorLayout::new(&world.scene, b.mirror_grid, b.patch_grid);
    let mut source = RayIdSource::new(&world, layout);
    let eye = glam::Vec3::new(3.0, 1.5, 5.0);
    let rect = Rect3::new(glam::Vec3::new(2.4, 0.9, 4.0), glam::Vec3::X * 1.2, glam::Vec3::Y * 1.2);
    let coarse = OffAxisFrustum { eye, rect, width: 32, height: 32, near: 0.05, jitter: glam::Vec2::ZERO };
    let k = 4;
    let fine = OffAxisFrustum { width: 32 * k, height: 32 * k, ..coarse };
    let images = source.render_batch(&[coarse, fine]).unwrap();
    let ids = |img: &[u32]| img.iter().copied().filter(|&id| id != 0).collect::<BTreeSet<u32>>();
    let (plain, finer) = (ids(&images[0]), ids(&images[1]));
    let subs = refine(&world, &layout, mirrorvis::scene::NO_MIRROR, &coarse, &images[0], None, k);
    let added: BTreeSet<u32> = subs.iter().map(|s| s.id).filter(|id| !plain.contains(id)).collect();
    let missed_by_plain: BTreeSet<u32> = finer.difference(&plain).copied().collect();
    let invented = added.difference(&finer).count();
    let recovered = added.intersection(&missed_by_plain).count();
    println!(
        "coarse {} ids, finer {}, coarse misses {}, refinement adds {} ({recovered} of the misses, {invented} not in the finer image)",
        plain.len(),
        finer.len(),
        missed_by_plain.len(),
        added.len()
    );
    assert!(missed_by_plain.len() > 100, "the coarse image should miss many sphere polygons");
    // The same points, computed along two roundings of the same coordinates: an edge hit may
    // differ, never more than a few.
    assert!(invented * 100 <= added.len(), "{invented} of {} added ids are not in the finer image", added.len());
    assert!(recovered * 100 >= missed_by_plain.len() * 99, "recovered {recovered} of {}", missed_by_plain.len());
    // Every sub-sample lies in its texel and is seen along its own ray.
    for s in &subs {
        assert!(s.pixel < 32 * 32 && s.id != images[0][s.pixel as usize]);
    }
}
