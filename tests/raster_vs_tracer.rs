//! The point of the raster core: on every adapter present (lavapipe, llvmpipe), brute-force GPU
//! frames equal the ray tracer's within the tolerances declared beside each scene, and frustum
//! culling never changes an image.

mod common;

use mirrorvis::compare::tolerance::Tolerances;
use mirrorvis::compare::{compare_frames, write_difference_images};
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::tracer::trace_frame;

fn adapters() -> Vec<GpuContext> {
    let all: Vec<GpuContext> = GpuContext::all(wgpu::Backends::VULKAN | wgpu::Backends::GL)
        .into_iter()
        .filter_map(|c| c.map_err(|e| eprintln!("adapter skipped: {e}")).ok())
        .collect();
    assert!(!all.is_empty(), "no GPU adapter: install mesa-vulkan-drivers (see .ci/run)");
    all
}

#[test]
fn brute_matches_tracer_on_every_scene_view_and_adapter() {
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for manifest in common::all_manifests() {
        let world = mirrorvis::World::load(&manifest, &common::no_cache()).unwrap();
        let tol_path = manifest.with_file_name("tolerances.toml");
        let tolerances = Tolerances::read(&tol_path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!world.scene.views.is_empty(), "{}: no named views to test", world.scene.name);
        for ctx in adapters() {
            let adapter = format!("{} ({})", ctx.report.name, ctx.report.backend);
            let mut renderer = Renderer::new(ctx, &world).unwrap();
            for (name, v) in &world.scene.views {
                let tol = tolerances
                    .raster_vs_tracer
                    .iter()
                    .find(|t| t.applies_to(name))
                    .unwrap_or_else(|| panic!("{}: no tolerance for view {name}", tol_path.display()));
                let cam = v.camera(tol.size[0], tol.size[1], world.scene.near);
                let (reference, _) = trace_frame(&world, &cam, tol.depth);
                let (frame, stats) = renderer.render(&cam, tol.depth, RasterMode::Brute).unwrap();
                let c = compare_frames(&reference, &frame).unwrap();
                let worst = c.max_unexplained_rate();
                report.push(format!(
                    "{:<20} {:<14} {:<34} unexplained {:.2e}  mismatch {:?}  FLIP {:.4}  paths {}",
                    world.scene.name,
                    name,
                    adapter,
                    worst,
                    c.layers.iter().map(|l| format!("{:.1e}", l.mismatch_rate)).collect::<Vec<_>>(),
                    c.flip_mean,
                    stats.mirror_paths
                ));
                if worst > tol.max_unexplained_id_mismatch || c.flip_mean > tol.max_flip_mean {
                    let dir = std::env::temp_dir().join(format!(
                        "mirrorvis-raster-fail-{}-{name}-{}",
                        world.scene.name, renderer.ctx.report.backend
                    ));
                    std::fs::create_dir_all(&dir).unwrap();
                    mirrorvis::output::write_frame(&dir.join("actual"), &frame).unwrap();
                    mirrorvis::output::write_frame(&dir.join("expected"), &reference).unwrap();
                    write_difference_images(&reference, &frame, &dir).unwrap();
                    failures.push(format!(
                        "{} / {name} / {adapter}: unexplained {worst:.2e} (max {}), FLIP {:.4} (max {}); images in {}",
                        world.scene.name,
                        tol.max_unexplained_id_mismatch,
                        c.flip_mean,
                        tol.max_flip_mean,
                        dir.display()
                    ));
                }
                // Frustum culling must not change a single id.
                let (culled, cstats) = renderer.render(&cam, tol.depth, RasterMode::Frustum).unwrap();
                assert_eq!(culled.ids, frame.ids, "{} / {name} / {adapter}: frustum changed the ids", world.scene.name);
                assert!(
                    cstats.triangles_direct + cstats.triangles_reflected
                        <= stats.triangles_direct + stats.triangles_reflected
                );
            }
        }
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn missing_or_empty_tolerances_fail() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tolerances.toml");
    assert!(Tolerances::read(&p).unwrap_err().to_string().contains("tolerances.toml"));
    std::fs::write(&p, "raster_vs_tracer = []\n").unwrap();
    assert!(Tolerances::read(&p).unwrap_err().to_string().contains("empty"));
}

/// The composite's arithmetic (layer 0 written composited, the in-place one-bounce pass, the
/// deeper composite) against the tracer's, pixel by pixel: where every ID layer agrees and a
/// reflection is seen, the colours must agree to within the shading interpolation's rounding
/// (measured ≤ 7.1e-4, CornellBox-Mirror, whose background is not black; dropping the
/// `− k·background` term gives 0.31; the bound is `max_reflected_colour_difference` beside each
/// scene). FLIP means would hide a wrong blend confined to mirrors. 160×120 on the default
/// adapter: the arithmetic does not depend on the size.
#[test]
fn colour_matches_tracer_where_every_layer_agrees() {
    let mut report = Vec::new();
    let mut compared = 0;
    for manifest in common::all_manifests() {
        let world = mirrorvis::World::load(&manifest, &common::no_cache()).unwrap();
        let tol_path = manifest.with_file_name("tolerances.toml");
        let tolerances = Tolerances::read(&tol_path).unwrap_or_else(|e| panic!("{e}"));
        let mut renderer = Renderer::new(GpuContext::new().unwrap(), &world).unwrap();
        for (name, v) in &world.scene.views {
            let tol = tolerances
                .raster_vs_tracer
                .iter()
                .find(|t| t.applies_to(name))
                .unwrap_or_else(|| panic!("{}: no tolerance for view {name}", tol_path.display()));
            let cam = v.camera(160, 120, world.scene.near);
            // Depth 1 composites in place, depth 3 in the composite pass.
            for depth in [1, 3] {
                let (reference, _) = trace_frame(&world, &cam, depth);
                let (frame, _) = renderer.render(&cam, depth, RasterMode::Brute).unwrap();
                let (mut worst, mut agreeing, mut reflected) = (0.0f32, 0, 0);
                for i in 0..frame.color.len() {
                    if !frame.ids.iter().zip(&reference.ids).all(|(a, b)| a[i] == b[i]) {
                        continue;
                    }
                    agreeing += 1;
                    if frame.ids[1][i] != 0 {
                        reflected += 1;
                        compared += 1;
                        let d = (frame.color[i] - reference.color[i]).abs().max_element();
                        worst = worst.max(d);
                    }
                }
                report.push(format!("{:<20} {:<14} depth {depth}: {agreeing} agreeing pixels, {reflected} of them seeing a reflection, max colour difference there {worst:.2e}", world.scene.name, name));
                assert!(agreeing * 2 > frame.color.len(), "{} / {name}: most pixels must agree", world.scene.name);
                assert!(
                    worst as f64 <= tol.max_reflected_colour_difference,
                    "{} / {name} / depth {depth}: colour differs by {worst:.2e} (max {}) where every ID layer agrees",
                    world.scene.name,
                    tol.max_reflected_colour_difference
                );
            }
        }
    }
    println!("{}", report.join("\n"));
    assert!(compared > 10_000, "only {compared} reflected pixels compared: the views must see mirrors");
}
