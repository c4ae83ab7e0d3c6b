//! Occlusion culling (two-phase hierarchical Z) against frames without it, on every named view of
//! every scene at depths 1 and 3, with the history the previous view left (another camera: stale)
//! and with the same camera's: every pixel where the two frames differ must show, in the frame
//! without occlusion, a polygon whose cluster the occlusion frame drew too — a tie between
//! coplanar polygons drawn in another order — never one the occlusion test dropped (a false
//! cull). The share of ties is reported.

mod common;

use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::ids::PolygonId;
use mirrorvis::World;

/// Compares an occlusion frame with a frustum-culled one; returns the differing pixels per layer
/// (all ties) and panics on a false cull.
fn false_culls(world: &World, renderer: &mut Renderer, camera: &Camera, depth: u32, what: &str) -> Vec<usize> {
    let scene = &world.scene;
    let clusters = scene.clusters();
    let (frustum, _) = renderer.render(camera, depth, RasterMode::Frustum).unwrap();
    let (occluded, stats) = renderer.render(camera, depth, RasterMode::Occlusion).unwrap();
    let report = stats.occlusion.as_ref().expect("occlusion figures");
    let (drawn, mirrors) = renderer.occlusion_drawn().unwrap();
    let mut ties = vec![0; frustum.ids.len()];
    for layer in 0..frustum.ids.len() {
        for px in 0..frustum.ids[layer].len() {
            let (a, b) = (frustum.ids[layer][px], occluded.ids[layer][px]);
            // A difference in a layer below changes every layer above it: attributed there.
            if a == b || (0..layer).any(|k| frustum.ids[k][px] != occluded.ids[k][px]) {
                continue;
            }
            assert!(a != 0, "{what}: layer {layer} pixel {px}: the frame without occlusion shows nothing, the occlusion frame polygon {b}");
            let cluster = clusters.cluster_of(PolygonId(a));
            // The mirror this layer's pixel is seen through: the layer below's polygon.
            let mirror = (layer > 0).then(|| scene.mirror_of(PolygonId(frustum.ids[layer - 1][px])).expect("seen through a mirror"));
            let untested = layer == 0 && scene.mirror_of(PolygonId(a)).is_some();
            let was_drawn = untested
                || drawn.get(layer).is_some_and(|level| {
                    level.iter().any(|&(path, c)| c == cluster && (layer == 0 || mirrors[path] == mirror))
                });
            assert!(
                was_drawn,
                "{what}: layer {layer} pixel {px}: polygon {a} (cluster {cluster}) is visible but the occlusion test dropped it; {:?}",
                report.levels
            );
            ties[layer] += 1;
        }
    }
    ties
}

fn check_scene(world: &World, size: (u32, u32)) {
    let mut renderer = Renderer::new(GpuContext::new().expect("a GPU adapter (lavapipe in CI)"), world).unwrap();
    let pixels = (size.0 * size.1) as f64;
    for depth in [1, 3] {
        renderer.reset_occlusion_history();
        for (name, view) in &world.scene.views {
            let camera = view.camera(size.0, size.1, world.scene.near);
            for history in ["previous view's history", "its own history"] {
                let what = format!("{} {name} depth {depth} ({history})", world.scene.name);
                let ties = false_culls(world, &mut renderer, &camera, depth, &what);
                eprintln!("{what}: no false cull; ties per layer {ties:?}");
                // Ties are pixels where coplanar polygons meet: rare, or the scene is broken.
                assert!(ties.iter().all(|&t| (t as f64) < 1e-2 * pixels), "{what}: {ties:?}");
            }
        }
    }
}

#[test]
fn occlusion_culling_drops_no_visible_cluster_in_any_named_view() {
    for manifest in common::all_manifests() {
        let world = World::load(&manifest, &common::no_cache()).unwrap();
        check_scene(&world, (160, 120));
    }
}
