//! Overlay frames from the baked database against brute-force frames: equal ID layers except
//! where the PVS missed a polygon (each such pixel is attributed to the missing polygon), no
//! reflected work where no mirror is seen, and eyes on cell and region boundaries or outside.

mod common;

use glam::Vec3;
use mirrorvis::geometry::Camera;
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::ids::PolygonId;
use mirrorvis::pvs::Preset;
use mirrorvis::walk::{Fallback, FrameMode, Lookup, WalkRenderer};
use mirrorvis::World;

/// Compares an overlay frame with a brute frame (depth 1) and attributes every differing
/// pixel: the brute polygon there must be missing from the set the overlay drew for that
/// layer. Returns the share of differing pixels per layer.
fn overlay_against_brute(walk: &mut WalkRenderer, camera: &Camera) -> [f64; 2] {
    let (brute, brute_stats) = walk.render(camera, 1, FrameMode::Brute).unwrap();
    let lookup = walk.pvs.as_ref().unwrap().lookup(&walk.world.scene, camera);
    let Lookup::Sets(sets, _) = lookup else { panic!("eye {} should be in a baked cell", camera.eye) };
    let clusters = walk.world.scene.clusters();
    let polygons = sets.to_polygons(clusters);
    let (overlay, stats) = walk.render(camera, 1, FrameMode::Overlay).unwrap();
    assert!(stats.fallback.is_none());
    // Overlay ⊆ brute in drawn polygons, level by level.
    assert!(
        stats.polygons_direct <= brute_stats.polygons_direct
            && stats.polygons_reflected <= brute_stats.polygons_reflected,
        "{stats:?} vs {brute_stats:?}"
    );
    let all: std::collections::BTreeSet<PolygonId> = walk.world.scene.drawn_polygon_ids().collect();
    let direct_polygons: std::collections::BTreeSet<PolygonId> =
        polygons.direct.iter().map(|&id| PolygonId(id)).filter(|id| all.contains(id)).collect();
    // Table 1's columns against counts made here: brute force submits every drawn polygon
    // directly, the overlay what of its direct set's clusters the frustum keeps (each drawn
    // polygon counted once); drawn is direct + reflected, and both frames drew.
    assert_eq!(brute_stats.polygons_direct, all.len() as u64);
    assert!(stats.polygons_direct > 0 && stats.polygons_direct <= direct_polygons.len() as u64, "{stats:?}");
    for s in [&stats, &brute_stats] {
        assert_eq!(s.polygons_drawn, s.polygons_direct + s.polygons_reflected);
        assert!(s.triangles_submitted >= s.polygons_drawn && s.frame_seconds > 0.0, "{s:?}");
    }
    let mut shares = [0.0; 2];
    for (layer, share) in shares.iter_mut().enumerate() {
        let (b, o) = (&brute.ids[layer], &overlay.ids[layer]);
        let mut differing = 0;
        for (px, (&bi, &oi)) in b.iter().zip(o).enumerate() {
            if bi == oi {
                continue;
            }
            differing += 1;
            if layer == 1 && brute.ids[0][px] != overlay.ids[0][px] {
                // The direct layer already differs here (attributed above): a polygon missing in
                // front of a mirror, or a mirror hidden by one, changes the reflection too.
                continue;
            }
            let drawn = if layer == 0 {
                sets.holds(None, PolygonId(bi), clusters)
            } else {
                // The mirror this pixel reflects in: the direct layer's polygon.
                let mirror =
                    walk.world.scene.mirror_of(PolygonId(brute.ids[0][px])).expect("a layer-1 pixel lies on a mirror");
                sets.holds(Some(mirror), PolygonId(bi), clusters)
            };
            assert!(bi != 0 && !drawn, "layer {layer} pixel {px}: brute shows polygon {bi}, overlay {oi}, yet polygon {bi} was drawn: not a PVS miss");
        }
        *share = differing as f64 / b.len() as f64;
    }
    shares
}

fn walk_renderer(world: &World, preset: Preset) -> WalkRenderer<'_> {
    WalkRenderer::new(
        world,
        Renderer::new(GpuContext::new().expect("a GPU adapter (lavapipe in CI)"), world).unwrap(),
        Some(common::baked_runtime(world, preset)),
    )
}

#[test]
fn paper_hall_overlay_equals_brute_except_for_attributed_pvs_misses() {
    let world = common::world("paper-hall");
    let mut walk = walk_renderer(&world, Preset::Fast);
    for (name, view) in &world.scene.views {
        let camera = view.camera(320, 240, world.scene.near);
        let shares = overlay_against_brute(&mut walk, &camera);
        eprintln!("paper-hall {name}: PVS pixel error {:.2e} (direct), {:.2e} (reflected)", shares[0], shares[1]);
        // The fast preset is coarse; the bound only guards against a broken overlay.
        assert!(shares[0] < 0.1 && shares[1] < 0.1, "{name}: {shares:?}");
    }
}

#[test]
fn two_mirrors_overlay_equals_brute_except_for_attributed_pvs_misses() {
    let world = common::world("two-mirrors");
    let mut walk = walk_renderer(&world, Preset::Paper);
    for view in world.scene.views.values() {
        let shares = overlay_against_brute(&mut walk, &view.camera(320, 240, world.scene.near));
        assert!(shares[0] < 0.01 && shares[1] < 0.02, "{shares:?}");
    }
}

#[test]
fn the_overlay_never_draws_more_than_frustum_culling_and_small_frames_cost_no_triangle_upload() {
    // PVS ∩ frustum: every pass keeps only its set's clusters inside its culling planes, the
    // planes frustum culling uses on the whole scene, so per pass the overlay draws a subset.
    let world = common::world("paper-hall");
    let mut walk = walk_renderer(&world, Preset::Fast);
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        let overlay = walk.draw(&camera, 1, FrameMode::Overlay).unwrap();
        let frustum = walk.draw(&camera, 1, FrameMode::Frustum).unwrap();
        assert!(overlay.fallback.is_none(), "{name}");
        assert!(
            overlay.raster.triangles_direct <= frustum.raster.triangles_direct
                && overlay.raster.triangles_reflected <= frustum.raster.triangles_reflected,
            "{name}: overlay {:?} against frustum {:?}",
            (overlay.raster.triangles_direct, overlay.raster.triangles_reflected),
            (frustum.raster.triangles_direct, frustum.raster.triangles_reflected)
        );
        // The upload is the indirect arguments (20 bytes a range) and the uniform blocks: no
        // index list, so it stays far below the triangles' own 12 bytes each.
        let ranges = overlay.raster.index_ranges;
        assert!(ranges > 0 && overlay.upload_bytes < 20 * ranges + 8192, "{name}: {overlay:?}");
        assert!(overlay.upload_bytes < 12 * overlay.triangles_submitted, "{name}: {overlay:?}");
        assert!(overlay.cpu_seconds > 0.0 && overlay.cpu_seconds <= overlay.frame_seconds, "{name}");
        // Planning is a part of the raster's CPU time, which is a part of the frame's.
        let raster = &overlay.raster;
        assert!(raster.plan_seconds > 0.0 && raster.plan_seconds <= raster.cpu_seconds, "{name}: {raster:?}");
        assert!(raster.cpu_seconds <= overlay.cpu_seconds, "{name}: {overlay:?}");
    }
}

#[test]
fn the_ideal_frame_draws_what_the_tracer_sees_and_equals_brute_force_but_for_sub_pixel_polygons() {
    let world = common::world("two-mirrors");
    let mut walk = walk_renderer(&world, Preset::Paper);
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        let (truth, _) = mirrorvis::tracer::trace_frame(&world, &camera, 1);
        let ideal_set = mirrorvis::walk::frame::ideal_set(&world, &truth);
        let (brute, _) = walk.render(&camera, 1, FrameMode::Brute).unwrap();
        let (ideal, stats) = walk.render(&camera, 1, FrameMode::Ideal).unwrap();
        // It draws exactly the polygons the tracer's layer 0 shows, and through each mirror those
        // its layer 1 shows.
        let seen: std::collections::BTreeSet<u32> = truth.ids[0].iter().copied().filter(|&id| id != 0).collect();
        assert_eq!(ideal_set.direct, seen.iter().copied().collect::<Vec<_>>(), "{name}");
        assert_eq!(stats.polygons_direct, seen.len() as u64, "{name}");
        assert!(stats.polygons_drawn < brute.ids[0].len() as u64 && stats.polygons_drawn > 0);
        // Where its frame differs from brute force, brute force shows a polygon the ideal set
        // lacks (seen by the rasteriser but by no pixel-centre ray): never a wrong surface.
        for layer in 0..2 {
            let mut differing = 0;
            for (px, (&b, &i)) in brute.ids[layer].iter().zip(&ideal.ids[layer]).enumerate() {
                if b == i || (layer == 1 && brute.ids[0][px] != ideal.ids[0][px]) {
                    continue;
                }
                differing += 1;
                // Layer 0 draws the direct set; layer 1 the set of the mirror layer 0 shows.
                let mirror = if layer == 0 { None } else { world.scene.mirror_of(PolygonId(brute.ids[0][px])) };
                let lacks = b != 0
                    && (layer == 0 || mirror.is_some())
                    && ideal_set.ids(mirror).is_none_or(|s| s.binary_search(&b).is_err());
                assert!(lacks, "{name} layer {layer} pixel {px}: brute {b}, ideal {i}, yet {b} is in the ideal set");
            }
            assert!((differing as f64) < 0.01 * brute.ids[layer].len() as f64, "{name} layer {layer}: {differing}");
        }
    }
}

#[test]
fn no_mirror_in_sight_means_no_reflected_work() {
    let world = common::world("paper-hall");
    let mut walk = walk_renderer(&world, Preset::Fast);
    // The library sees no mirror: overlay draws nothing reflected and no reflection pass.
    let camera = world.scene.views["library"].camera(160, 120, world.scene.near);
    let s = walk.draw(&camera, 1, FrameMode::Overlay).unwrap();
    assert_eq!((s.polygons_reflected, s.raster.triangles_reflected, s.raster.mirror_paths), (0, 0, 0), "{s:?}");
    // Looking away from both mirrors, in the hall itself: frustum and overlay skip them.
    let away = Camera {
        eye: Vec3::new(24.0, 1.7, 10.0),
        target: Vec3::new(24.0, 1.7, 30.0),
        up: Vec3::Y,
        vfov_deg: 40.0,
        width: 160,
        height: 120,
        near: world.scene.near,
    };
    for mode in [FrameMode::Frustum, FrameMode::Overlay] {
        let s = walk.draw(&away, 1, mode).unwrap();
        assert_eq!(s.raster.triangles_reflected, 0, "{mode:?}: {s:?}");
    }
    // Brute force pays for both mirrors regardless.
    assert!(walk.draw(&away, 1, FrameMode::Brute).unwrap().raster.triangles_reflected > 0);
}

#[test]
fn eyes_on_cell_and_region_boundaries_and_outside() {
    let world = common::world("paper-hall");
    let mut walk = walk_renderer(&world, Preset::Fast);
    let grid = *walk.pvs.as_ref().unwrap().grid();
    let region = world.scene.view_region;
    let cell = grid.cell_bounds(44);
    let look = |eye: Vec3| Camera {
        eye,
        target: eye + Vec3::new(0.3, -0.1, -1.0),
        up: Vec3::Y,
        vfov_deg: 60.0,
        width: 160,
        height: 120,
        near: world.scene.near,
    };
    // On an inner cell boundary and exactly on the region's faces and corners: overlay frames.
    for eye in [
        Vec3::new(cell.max.x, 1.6, cell.center().z),
        Vec3::new(cell.min.x, 1.6, cell.min.z),
        region.min,
        region.max,
        Vec3::new(region.max.x, 1.6, 16.0),
    ] {
        let s = walk.draw(&look(eye), 1, FrameMode::Overlay).unwrap();
        assert!(s.fallback.is_none(), "eye {eye}: {:?}", s.fallback);
        assert!(s.pvs.is_some());
    }
    // Just outside: a frustum frame that says why, not an error.
    for eye in [region.max + Vec3::splat(1e-3), Vec3::new(24.0, 3.5, 16.0), Vec3::new(-5.0, 1.6, 16.0)] {
        let (frame, s) = walk.render(&look(eye), 1, FrameMode::Overlay).unwrap();
        let why = s.fallback.unwrap_or_else(|| panic!("eye {eye} is outside the region"));
        assert_eq!(why, Fallback::OutsideRegion { eye });
        assert!(why.to_string().contains("outside the view region"), "{why}");
        assert_eq!((s.mode, s.raster.mode), (FrameMode::Overlay, FrameMode::Frustum));
        assert_eq!(frame.ids.len(), 2);
    }
}

#[test]
fn overlay_without_a_database_is_a_clear_error() {
    let world = common::world("two-mirrors");
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new().unwrap(), &world).unwrap(), None);
    let camera = world.scene.views.values().next().unwrap().camera(64, 48, world.scene.near);
    let e = walk.draw(&camera, 1, FrameMode::Overlay).unwrap_err();
    assert!(matches!(e, mirrorvis::Error::Param { field: "pvs", .. }), "{e}");
    // The command line names the flag.
    assert!(mirrorvis::cli::cli_message(&e).starts_with("--pvs "), "{e}");
}

/// Overlay frames deeper than one bounce: levels 2 and deeper are frustum-culled whole-scene
/// draws (the beam tree is not built), so wherever the PVS-drawn layers 0 and 1 agree with brute
/// force, every deeper layer must agree too — and the deeper layers must show something.
#[test]
fn overlay_deeper_than_one_bounce_agrees_with_brute_where_the_first_bounce_does() {
    let world = common::world("two-mirrors");
    let mut walk = walk_renderer(&world, Preset::Paper);
    for (name, view) in &world.scene.views {
        let camera = view.camera(160, 120, world.scene.near);
        let (brute, _) = walk.render(&camera, 3, FrameMode::Brute).unwrap();
        let (overlay, stats) = walk.render(&camera, 3, FrameMode::Overlay).unwrap();
        assert!(stats.fallback.is_none(), "{name}");
        assert_eq!((brute.ids.len(), overlay.ids.len()), (4, 4));
        let deep_pixels = overlay.ids[2].iter().filter(|&&id| id != 0).count();
        assert!(deep_pixels > 100, "{name}: the view should see a second bounce ({deep_pixels} px)");
        let mut agreeing_first = 0;
        for px in 0..brute.ids[0].len() {
            if (0..2).all(|k| brute.ids[k][px] == overlay.ids[k][px]) {
                agreeing_first += 1;
                for k in 2..4 {
                    assert_eq!(brute.ids[k][px], overlay.ids[k][px], "{name}: layer {k} at pixel {px}");
                }
            }
        }
        assert!(agreeing_first * 10 > brute.ids[0].len() * 9, "{name}: layers 0-1 mostly agree");
    }
}
