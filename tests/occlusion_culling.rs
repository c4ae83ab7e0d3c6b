//! Occlusion culling (two-phase hierarchical Z) against frames without it: on every named view of
//! every scene at depths 1 and 3 — three frames per view, the first with the history the previous
//! view left (another camera: stale), then the view's own — along every camera path (the history
//! the previous frame of the path left), and inside the overlay (PVS ∩ frustum ∩ occlusion
//! against PVS ∩ frustum). Every pixel where the two frames differ must show, in the frame
//! without occlusion, a polygon whose cluster the occlusion frame drew too — a tie between
//! coplanar polygons drawn in another order — never one the occlusion test dropped (a false
//! cull). Ties are counted and bounded.

mod common;

use mirrorvis::bake::{bake_with, SourceChoice};
use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::ids::PolygonId;
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::tracer::Frame;
use mirrorvis::walk::path::path_views;
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};
use mirrorvis::World;

/// Checks `occluded` (just drawn by `renderer` with occlusion culling) against `reference` (the
/// same camera without it): panics on a false cull, returns the ties per layer.
fn false_culls(world: &World, renderer: &Renderer, reference: &Frame, occluded: &Frame, what: &str) -> Vec<usize> {
    let scene = &world.scene;
    let clusters = scene.clusters();
    let (drawn, mirrors) = renderer.occlusion_drawn().unwrap();
    let mut ties = vec![0; reference.ids.len()];
    for layer in 0..reference.ids.len() {
        for px in 0..reference.ids[layer].len() {
            let (a, b) = (reference.ids[layer][px], occluded.ids[layer][px]);
            // A difference in a layer below changes every layer above it: attributed there.
            if a == b || (0..layer).any(|k| reference.ids[k][px] != occluded.ids[k][px]) {
                continue;
            }
            assert!(a != 0, "{what}: layer {layer} pixel {px}: nothing without occlusion, polygon {b} with it");
            let cluster = clusters.cluster_of(PolygonId(a));
            // The mirror this layer's pixel is seen through: the layer below's polygon.
            let mirror = (layer > 0)
                .then(|| scene.mirror_of(PolygonId(reference.ids[layer - 1][px])).expect("seen through a mirror"));
            // The direct view's mirrors are drawn without the test (they mark the stencil).
            let untested = layer == 0 && scene.mirror_of(PolygonId(a)).is_some();
            let was_drawn = untested
                || drawn.get(layer).is_some_and(|level| {
                    level.iter().any(|&(path, c)| c == cluster && (layer == 0 || mirrors[path] == mirror))
                });
            assert!(was_drawn, "{what}: layer {layer} pixel {px}: polygon {a} (cluster {cluster}) is visible but the occlusion test dropped it");
            ties[layer] += 1;
        }
    }
    // Ties are pixels where coplanar polygons meet: rare, or the test is broken.
    let pixels = reference.ids[0].len() as f64;
    assert!(ties.iter().all(|&t| (t as f64) < 1e-2 * pixels), "{what}: ties {ties:?}");
    ties
}

fn renderer(world: &World) -> Renderer {
    Renderer::new(GpuContext::new().expect("a GPU adapter (lavapipe in CI)"), world).unwrap()
}

/// Renders `camera` without and with occlusion culling and checks the pair.
fn check_camera(world: &World, renderer: &mut Renderer, camera: &Camera, depth: u32, what: &str) -> u64 {
    let (reference, _) = renderer.render(camera, depth, RasterMode::Frustum).unwrap();
    let (occluded, stats) = renderer.render(camera, depth, RasterMode::Occlusion).unwrap();
    let ties = false_culls(world, renderer, &reference, &occluded, what);
    let report = stats.occlusion.expect("an occlusion frame reports its figures");
    let candidates: u64 = report.levels.iter().map(|l| l.candidates).sum();
    let drawn: u64 = report.levels.iter().map(|l| l.clusters_drawn).sum();
    eprintln!("{what}: no false cull; {drawn} of {candidates} clusters drawn, ties per layer {ties:?}");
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
    let params = BakeParams::for_scene(Preset::Fast, &world.scene);
    let (db, _) = bake_with(&world, &params, SourceChoice::Ray, false).unwrap();
    let runtime = PvsRuntime::new(&world.scene, db).unwrap();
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
