//! The point of the raster core: on every adapter present (lavapipe, llvmpipe), brute-force GPU
//! frames equal the ray tracer's within the tolerances declared beside each scene, and frustum
//! culling never changes an image.

mod common;

use mirrorvis::compare::tolerance::Tolerances;
use mirrorvis::compare::{compare_and_classify, write_difference_images};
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

/// Every mismatch of every (scene, view, depth 1 and 3, adapter) is classified by the tracer:
/// `real` (nothing explains it) must stay at `max_real` (0), ties and edges within their
/// measured bounds. `cargo test --test raster_vs_tracer brute -- --nocapture` prints the table
/// the bounds in tolerances.toml were set from.
#[test]
fn brute_matches_tracer_on_every_scene_view_and_adapter() {
    let (mut report, mut failures) = (Vec::new(), Vec::new());
    for manifest in common::all_manifests() {
        let (world, tolerances) = load(&manifest);
        brute_matches_tracer(&world, &tolerances, &mut report, &mut failures);
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Both checks on the million-triangle kitchen (dense meshes, two-sided, coplanar duplicates),
/// loaded once, in a test of its own so that it runs beside the others.
#[test]
fn brute_and_colour_match_tracer_on_the_kitchen() {
    let (world, tolerances) = load(&common::manifest("kitchen"));
    let (mut report, mut failures) = (Vec::new(), Vec::new());
    brute_matches_tracer(&world, &tolerances, &mut report, &mut failures);
    let compared = colour_matches_tracer(&world, &tolerances, &mut report);
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(compared > 1_000, "only {compared} reflected pixels compared: the views must see the floor mirror");
}

/// The `[[raster_vs_tracer]]` entry of the scene's tolerances that applies to view `name`.
fn tolerance_for<'a>(
    world: &mirrorvis::World,
    tolerances: &'a Tolerances,
    name: &str,
) -> &'a mirrorvis::compare::tolerance::RasterVsTracer {
    tolerances
        .raster_vs_tracer
        .iter()
        .find(|t| t.applies_to(name))
        .unwrap_or_else(|| panic!("{}'s tolerances.toml: no tolerance for view {name}", world.scene.name))
}

fn load(manifest: &std::path::Path) -> (mirrorvis::World, Tolerances) {
    let world = mirrorvis::World::load(manifest, &common::no_cache()).unwrap();
    let tolerances = Tolerances::read(&manifest.with_file_name("tolerances.toml")).unwrap_or_else(|e| panic!("{e}"));
    (world, tolerances)
}

/// One scene of the brute-force check: a table row per (view, adapter, depth) into `report`,
/// every bound exceeded into `failures` (with the frames and difference images written).
fn brute_matches_tracer(
    world: &mirrorvis::World,
    tolerances: &Tolerances,
    report: &mut Vec<String>,
    failures: &mut Vec<String>,
) {
    let tol_path = format!("{}'s tolerances.toml", world.scene.name);
    assert!(!world.scene.views.is_empty(), "{}: no named views to test", world.scene.name);
    for ctx in adapters() {
        let adapter = format!("{} ({})", ctx.report.name, ctx.report.backend);
        let mut renderer = Renderer::new(ctx, world).unwrap();
        for (name, v) in &world.scene.views {
            let tol = tolerance_for(world, tolerances, name);
            let cam = v.camera(tol.size[0], tol.size[1], world.scene.near);
            assert!(!tol.depths.is_empty(), "{}: no depths", tol_path);
            for &depth in &tol.depths {
                let (reference, _) = trace_frame(world, &cam, depth);
                let (frame, stats) = renderer.render(&cam, depth, RasterMode::Brute).unwrap();
                let c =
                    compare_and_classify(world, &cam, depth, &reference, &frame, None, &tolerances.classify).unwrap();
                let classes = c.classes.as_ref().unwrap();
                let per_layer: Vec<String> = classes
                    .layers
                    .iter()
                    .map(|l| format!("{}/{}/{}", l.counts.tie, l.counts.edge, l.counts.real))
                    .collect();
                report.push(format!(
                        "{:<20} {:<14} d{depth} {:<34} tie/edge/real per layer {:<40} 3x3-unexplained {:.2e}  FLIP {:.4}  paths {}",
                        world.scene.name,
                        name,
                        adapter,
                        per_layer.join(" "),
                        c.max_unexplained_rate(),
                        c.flip_mean,
                        stats.mirror_paths
                    ));
                let mut why = Vec::new();
                for l in &classes.layers {
                    let px = l.pixels as f64;
                    if l.counts.real > tol.max_real {
                        why.push(format!("layer {}: {} real (max {})", l.layer, l.counts.real, tol.max_real));
                    }
                    for (class, count, bound) in
                        [("tie", l.counts.tie, tol.max_tie_rate), ("edge", l.counts.edge, tol.max_edge_rate)]
                    {
                        if count as f64 / px > bound {
                            why.push(format!(
                                "layer {}: {class} rate {:.2e} (max {bound:.2e})",
                                l.layer,
                                count as f64 / px
                            ));
                        }
                    }
                }
                if c.flip_mean > tol.max_flip_mean {
                    why.push(format!("FLIP {:.4} (max {})", c.flip_mean, tol.max_flip_mean));
                }
                if !why.is_empty() {
                    let dir = std::env::temp_dir().join(format!(
                        "mirrorvis-raster-fail-{}-{name}-d{depth}-{}",
                        world.scene.name, renderer.ctx.report.backend
                    ));
                    std::fs::create_dir_all(&dir).unwrap();
                    mirrorvis::output::write_frame(&dir.join("actual"), &frame).unwrap();
                    mirrorvis::output::write_frame(&dir.join("expected"), &reference).unwrap();
                    write_difference_images(&reference, &frame, Some(classes), &dir).unwrap();
                    failures.push(format!(
                        "{} / {name} / depth {depth} / {adapter}: {}; worst real {:?}; images in {}",
                        world.scene.name,
                        why.join(", "),
                        classes.worst_real.iter().take(4).collect::<Vec<_>>(),
                        dir.display()
                    ));
                }
                // Frustum culling must not change a single id.
                let (culled, cstats) = renderer.render(&cam, depth, RasterMode::Frustum).unwrap();
                assert_eq!(culled.ids, frame.ids, "{} / {name} / {adapter}: frustum changed the ids", world.scene.name);
                assert!(
                    cstats.triangles_direct + cstats.triangles_reflected
                        <= stats.triangles_direct + stats.triangles_reflected
                );
            }
        }
    }
}

/// Every bound beside a scene is at most `BOUND_FACTOR` × its measured value (or the floor for
/// a measured 0), unless the entry says why; and no measured value exceeds its bound.
#[test]
fn tolerance_bounds_stay_near_their_measured_values() {
    let scale = common::SCALE_SCENES.iter().map(|s| common::manifest(s));
    for manifest in common::all_manifests().into_iter().chain(scale) {
        let tol_path = manifest.with_file_name("tolerances.toml");
        let tolerances = Tolerances::read(&tol_path).unwrap_or_else(|e| panic!("{e}"));
        for t in &tolerances.raster_vs_tracer {
            let loose = t.loose_bounds();
            assert!(
                loose.is_empty() || t.reason.is_some(),
                "{}: bounds loose without a reason: {loose:?}",
                tol_path.display()
            );
            let m = &t.measured;
            for (name, measured, bound) in [
                ("tie_rate", m.tie_rate, t.max_tie_rate),
                ("edge_rate", m.edge_rate, t.max_edge_rate),
                ("flip_mean", m.flip_mean, t.max_flip_mean),
                ("reflected_colour_difference", m.reflected_colour_difference, t.max_reflected_colour_difference),
            ] {
                assert!(
                    measured <= bound,
                    "{}: measured {name} {measured} above its bound {bound}",
                    tol_path.display()
                );
            }
            // `real` > 0 is an open bug, never a tolerance: it must say which pixels and why.
            assert!(
                t.max_real == 0 || t.reason.is_some(),
                "{}: max_real {} without a reason",
                tol_path.display(),
                t.max_real
            );
        }
    }
    // The check itself bites: a bound 10x its measured value, without a reason, is reported.
    let t: mirrorvis::compare::tolerance::Tolerances = toml::from_str(
        "[[raster_vs_tracer]]\nviews = [\"*\"]\nsize = [320, 240]\ndepths = [1]\nmax_real = 0\nmax_tie_rate = 1e-3\nmax_edge_rate = 1e-4\nmax_flip_mean = 0.02\nmax_reflected_colour_difference = 1e-3\nmeasured = { tie_rate = 1e-4, edge_rate = 1e-4, flip_mean = 0.002, reflected_colour_difference = 7e-4 }\n",
    )
    .unwrap();
    let names: Vec<&str> = t.raster_vs_tracer[0].loose_bounds().iter().map(|l| l.0).collect();
    assert_eq!(names, ["max_tie_rate", "max_flip_mean"]);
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
        let (world, tolerances) = load(&manifest);
        compared += colour_matches_tracer(&world, &tolerances, &mut report);
    }
    println!("{}", report.join("\n"));
    assert!(compared > 10_000, "only {compared} reflected pixels compared: the views must see mirrors");
}

/// One scene of the colour check: rows into `report`; returns the reflected pixels compared.
fn colour_matches_tracer(world: &mirrorvis::World, tolerances: &Tolerances, report: &mut Vec<String>) -> usize {
    let mut compared = 0;
    let mut renderer = Renderer::new(GpuContext::new().unwrap(), world).unwrap();
    for (name, v) in &world.scene.views {
        let tol = tolerance_for(world, tolerances, name);
        let cam = v.camera(160, 120, world.scene.near);
        // Depth 1 composites in place, depth 3 in the composite pass.
        for depth in [1, 3] {
            let (reference, _) = trace_frame(world, &cam, depth);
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
    compared
}
