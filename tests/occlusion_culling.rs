//! Occlusion culling (two-phase hierarchical Z) against frames without it: on every named view of
//! every scene at depths 1 and 3 — three frames per view, the first with the history the previous
//! view left (another camera: stale), then the view's own — along every camera path (the history
//! the previous frame of the path left), and inside the overlay (PVS ∩ frustum ∩ occlusion
//! against PVS ∩ frustum). Every pixel where the two frames differ must show, in the frame
//! without occlusion, a polygon the occlusion frame drew too (a triangle of it or more) — a tie
//! between coplanar polygons drawn in another order — never one the occlusion test dropped (a
//! false cull). Ties are counted and bounded.

mod common;

use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::pvs::Preset;
use mirrorvis::tracer::Frame;
use mirrorvis::verify::occlusion::judge_occlusion;
use mirrorvis::walk::path::path_views;
use mirrorvis::walk::{FrameMode, WalkRenderer};
use mirrorvis::World;

/// Checks `occluded` (just drawn by `renderer` with occlusion culling) against `reference` (the
/// same camera without it): no false cull, few ties. Returns the tie share.
fn false_culls(world: &World, renderer: &Renderer, reference: &Frame, occluded: &Frame, what: &str) -> f64 {
    let j = judge_occlusion(world, renderer, reference, occluded).unwrap();
    assert_eq!(
        j.false_cull_rate, 0.0,
        "{what}: a visible polygon was culled: (layer, pixel, polygon) {:?}",
        j.first_false_cull
    );
    // Ties are pixels where coplanar polygons meet: rare, or the test is broken.
    assert!(j.tie_rate < 1e-2, "{what}: ties {}", j.tie_rate);
    j.tie_rate
}

/// A renderer that runs the occlusion test wherever it has candidates (not only where it pays).
fn renderer(world: &World) -> Renderer {
    let mut r = Renderer::new(GpuContext::new().expect("a GPU adapter (lavapipe in CI)"), world).unwrap();
    r.occlusion_min_triangles_per_pixel = 0.0;
    r
}

/// Renders `camera` without and with occlusion culling and checks the pair.
fn check_camera(world: &World, renderer: &mut Renderer, camera: &Camera, depth: u32, what: &str) -> u64 {
    let (reference, plain) = renderer.render(camera, depth, RasterMode::Frustum).unwrap();
    let (occluded, stats) = renderer.render(camera, depth, RasterMode::Occlusion).unwrap();
    let ties = false_culls(world, renderer, &reference, &occluded, what);
    // Per path figures add up to the frame's, and a path never draws more with the test.
    for s in [&plain, &stats] {
        let sum = |f: fn(&mirrorvis::gpu::frame::PathFigures) -> u64| s.paths.iter().map(f).sum::<u64>();
        assert_eq!(sum(|p| p.polygons), s.polygons_direct + s.polygons_reflected, "{what}");
        assert_eq!(sum(|p| p.triangles), s.triangles_direct + s.triangles_reflected, "{what}");
    }
    for (a, b) in stats.paths.iter().zip(&plain.paths) {
        assert!(a.mirrors == b.mirrors && a.triangles <= b.triangles, "{what}: {a:?} against {b:?}");
    }
    let report = stats.occlusion.expect("an occlusion frame reports its figures");
    let candidates: u64 = report.levels.iter().map(|l| l.candidates).sum();
    let drawn: u64 = report.levels.iter().map(|l| l.clusters_drawn).sum();
    eprintln!("{what}: no false cull; {drawn} of {candidates} clusters drawn, ties {ties:.1e}");
    assert!(report.skipped.iter().all(|&s| !s), "{what}: nothing is skipped at 0 triangles per pixel");
    candidates - drawn
}

#[test]
fn occlusion_culling_drops_no_visible_cluster_in_any_named_view_or_camera_path() {
    let size = (160, 120);
    for manifest in common::all_manifests() {
        let world = World::load(&manifest, &common::no_cache()).unwrap();
        let mut renderer = renderer(&world);
        let mut culled = 0;
        for depth in [1, 3] {
            renderer.reset_occlusion_history();
            for (name, view) in &world.scene.views {
                let camera = view.camera(size.0, size.1, world.scene.near);
                for frame in 1..=3 {
                    let what = format!("{} {name} depth {depth} frame {frame}", world.scene.name);
                    culled += check_camera(&world, &mut renderer, &camera, depth, &what);
                }
            }
        }
        for (name, path) in &world.scene.paths {
            renderer.reset_occlusion_history();
            for (i, view) in path_views(path).iter().enumerate() {
                let camera = view.camera(size.0, size.1, world.scene.near);
                let what = format!("{} path {name} frame {i}", world.scene.name);
                culled += check_camera(&world, &mut renderer, &camera, 1, &what);
            }
        }
        eprintln!("{}: {culled} clusters culled in all", world.scene.name);
    }
}

#[test]
fn the_overlay_with_occlusion_culling_drops_no_visible_cluster_of_its_sets() {
    let world = common::world("paper-hall");
    let runtime = common::baked_runtime(&world, Preset::Fast);
    let mut walk = WalkRenderer::new(&world, renderer(&world), Some(runtime));
    let mut culled = 0;
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        for frame in 1..=3 {
            let what = format!("paper-hall {name} frame {frame}");
            let (reference, plain) = walk.render(&camera, 1, FrameMode::Overlay).unwrap();
            let (occluded, stats) = walk.render(&camera, 1, FrameMode::OverlayOcclusion).unwrap();
            assert!(plain.fallback.is_none() && stats.fallback.is_none(), "{what}");
            false_culls(&world, &walk.renderer, &reference, &occluded, &what);
            // Occlusion only removes clusters from the overlay's sets.
            assert!(stats.polygons_drawn <= plain.polygons_drawn, "{what}: {stats:?} against {plain:?}");
            let report = stats.raster.occlusion.expect("occlusion figures");
            culled += report.levels.iter().map(|l| l.candidates - l.clusters_drawn).sum::<u64>();
        }
    }
    assert!(culled > 0, "the paper hall's rooms hide one another: something must be culled");
}

#[test]
fn a_test_that_culls_everything_is_caught_as_false_culls() {
    let world = common::world("paper-hall");
    let mut renderer = renderer(&world);
    renderer.fault_occlusion_culls_all = true;
    let camera = world.scene.views["library"].camera(160, 120, world.scene.near);
    let (reference, _) = renderer.render(&camera, 1, RasterMode::Frustum).unwrap();
    let (occluded, _) = renderer.render(&camera, 1, RasterMode::Occlusion).unwrap();
    let j = judge_occlusion(&world, &renderer, &reference, &occluded).unwrap();
    // An empty history and a test that fails everything draw the mirrors alone.
    assert!(j.false_cull_rate > 0.5 && j.first_false_cull.is_some(), "{j:?}");
}

#[test]
fn a_level_too_light_to_pay_is_drawn_without_the_test_and_says_so() {
    let world = common::world("two-mirrors");
    let mut renderer = renderer(&world);
    renderer.occlusion_min_triangles_per_pixel = 1e9;
    let camera = world.scene.views.values().next().unwrap().camera(160, 120, world.scene.near);
    let (reference, plain) = renderer.render(&camera, 1, RasterMode::Frustum).unwrap();
    let (skipped, stats) = renderer.render(&camera, 1, RasterMode::Occlusion).unwrap();
    let report = stats.occlusion.expect("occlusion figures");
    assert!(!report.skipped.is_empty() && report.skipped.iter().all(|&s| s), "{report:?}");
    assert_eq!(report.pyramid_levels, 0, "no pyramid is built for skipped levels");
    assert_eq!(reference.ids, skipped.ids, "a skipped level is the frame without occlusion culling");
    assert_eq!(
        (stats.triangles_direct, stats.triangles_reflected),
        (plain.triangles_direct, plain.triangles_reflected)
    );
}

/// The per-triangle depth test culls triangles of clusters whose boxes pass, and false culls none,
/// on and off: the kitchen's dense views, where most triangles lie inside visible clusters.
#[test]
fn the_per_triangle_depth_test_culls_inside_visible_clusters_and_drops_nothing_visible() {
    let world = common::world("kitchen");
    let mut renderer = renderer(&world);
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        let mut triangles = [0u64; 2];
        for (depth, submitted) in triangles.iter_mut().enumerate() {
            renderer.occlusion_triangle_depth = depth == 1;
            renderer.reset_occlusion_history();
            for frame in 1..=3 {
                let what = format!("kitchen {name} triangle depth {} frame {frame}", depth == 1);
                let (reference, _) = renderer.render(&camera, 1, RasterMode::Frustum).unwrap();
                let (occluded, stats) = renderer.render(&camera, 1, RasterMode::Occlusion).unwrap();
                false_culls(&world, &renderer, &reference, &occluded, &what);
                *submitted = stats.triangles_direct + stats.triangles_reflected;
            }
        }
        eprintln!("kitchen {name}: {} triangles with the depth test, {} without", triangles[1], triangles[0]);
        assert!(triangles[1] < triangles[0], "kitchen {name}: the depth test culls nothing: {triangles:?}");
    }
}

/// Every level culls, whether it holds one path (whose transform and scissor the test reads from
/// its step) or several (each read from its path's block): paper-hall's rooms at depth 3, where
/// the hall's two mirrors give two paths at levels 1 and 2. A test that read the wrong transform
/// for a level of several paths would stay conservative and cull nothing there.
#[test]
fn levels_of_one_path_and_of_several_cull_alike() {
    let world = common::world("paper-hall");
    let mut renderer = renderer(&world);
    let mut levels_of_several = 0;
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        renderer.reset_occlusion_history();
        for frame in 1..=3 {
            let (_, stats) = renderer.render(&camera, 3, RasterMode::Occlusion).unwrap();
            if frame < 3 {
                continue;
            }
            let report = stats.occlusion.expect("occlusion figures");
            for (level, counts) in report.levels.iter().enumerate().filter(|(_, c)| c.candidates >= 100) {
                let paths = stats.paths.iter().filter(|p| p.level == level).count();
                levels_of_several += usize::from(paths > 1);
                eprintln!(
                    "paper-hall {name} level {level}, {paths} paths: {} of {} clusters drawn",
                    counts.clusters_drawn, counts.candidates
                );
                // At least a tenth of the candidates culled (half to all of them today).
                assert!(
                    10 * counts.clusters_drawn < 9 * counts.candidates,
                    "paper-hall {name} level {level} ({paths} paths): {counts:?}"
                );
            }
        }
    }
    assert!(levels_of_several > 0, "no level of several paths was tested");
}
