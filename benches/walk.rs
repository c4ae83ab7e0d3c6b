//! Walkthrough frames on paper-hall at 1024×768, one bounce (the paper's setting): overlay
//! (from the paper-preset PVS, baked once into the cache), with and without occlusion culling,
//! against occlusion culling alone, frustum and brute force, on
//! three views and along the `tour` path (24 frames), and a frame that draws nothing (the
//! per-pixel floor). Then the frame's CPU work alone at 1M triangles (the kitchen, default
//! preset, no GPU): the PVS lookup, and the draw list of every pass (mirror paths, per-cluster
//! culling, index ranges) for the overlay and for frustum culling. `cargo bench --bench walk`
//! (`-- frame_cpu` for the second group alone; its first run bakes the kitchen into the cache,
//! unless `MIRRORVIS_BENCH_KITCHEN_DB` names a database baked from it with the default preset).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mirrorvis::bake::{cached_bake, SourceChoice};
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::walk::path::path_views;
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};
use mirrorvis::{PrepareOptions, World};

fn walk(c: &mut Criterion) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&p, &PrepareOptions::default()).expect("scene loads");
    let params = BakeParams::for_scene(Preset::Paper, &world.scene);
    let cache = mirrorvis::diffuse::cache::default_cache_dir();
    let baked = cached_bake(&world, &params, SourceChoice::Auto, &cache, true).expect("bake");
    let pvs = PvsRuntime::new(&world.scene, baked.db).unwrap();
    let ctx = GpuContext::new().expect("a GPU adapter (mesa-vulkan-drivers)");
    eprintln!("adapter: {} ({}); PVS {}", ctx.report.name, ctx.report.backend, baked.path.display());
    let mut w = WalkRenderer::new(&world, Renderer::new(ctx, &world).unwrap(), Some(pvs));
    let mut g = c.benchmark_group("walk_frame");
    g.sample_size(10);
    // The occlusion modes' history is the frame before (a camera at rest; along the tour, the
    // previous frame of the tour).
    let modes =
        [FrameMode::Overlay, FrameMode::OverlayOcclusion, FrameMode::Occlusion, FrameMode::Frustum, FrameMode::Brute];
    for view in ["library", "hall-wall", "mirror-close"] {
        let cam = world.scene.views[view].camera(1024, 768, world.scene.near);
        for mode in modes {
            let s = w.draw(&cam, 1, mode).unwrap();
            eprintln!(
                "{view} {mode:?}: {} polygons direct + {} reflected, {} triangles",
                s.polygons_direct, s.polygons_reflected, s.triangles_submitted
            );
            g.bench_function(format!("paper-hall/{view}/{mode:?}/1024x768/depth1"), |b| {
                b.iter(|| w.draw(&cam, 1, mode).unwrap())
            });
        }
    }
    // A frame that draws nothing: what the targets, the composite and the readback-free
    // submission cost on their own (the per-pixel floor of every mode).
    let cam = world.scene.views["hall-wall"].camera(1024, 768, world.scene.near);
    let nothing = mirrorvis::gpu::VisibleSet::default();
    g.bench_function("paper-hall/nothing-drawn/1024x768", |b| {
        b.iter(|| w.renderer.draw_visible(&cam, 1, &nothing).unwrap())
    });
    let tour: Vec<_> = path_views(&world.scene.paths["tour"])
        .into_iter()
        .step_by(5)
        .take(24)
        .map(|v| v.camera(1024, 768, world.scene.near))
        .collect();
    g.throughput(Throughput::Elements(tour.len() as u64));
    for mode in modes {
        g.bench_function(format!("paper-hall/tour24/{mode:?}/1024x768/depth1"), |b| {
            b.iter(|| {
                for cam in &tour {
                    w.draw(cam, 1, mode).unwrap();
                }
            })
        });
    }
    g.finish();
}

fn frame_cpu(c: &mut Criterion) {
    use mirrorvis::gpu::frame::plan::{mirror_paths, path_work, FrameMirror, Plan};
    use mirrorvis::gpu::RasterMode;
    use mirrorvis::walk::visible::Lookup;
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/kitchen/scene.toml");
    let world = World::load(&p, &PrepareOptions::default()).expect("scene loads");
    let pvs = match std::env::var_os("MIRRORVIS_BENCH_KITCHEN_DB") {
        Some(db) => PvsRuntime::load(&world.scene, std::path::Path::new(&db)).expect("the database loads"),
        None => {
            let params = BakeParams::for_scene(Preset::Accurate, &world.scene);
            let cache = mirrorvis::diffuse::cache::default_cache_dir();
            let baked = cached_bake(&world, &params, SourceChoice::Ray, &cache, true).expect("bake");
            PvsRuntime::new(&world.scene, baked.db).unwrap()
        }
    };
    let (_, _, draws) = mirrorvis::gpu::upload::mesh_buffers(&world);
    let mirrors = FrameMirror::of_scene(&world.scene);
    let scene = &world.scene;
    eprintln!(
        "kitchen: {} triangles in {} clusters; the F sets' runs take {} bytes",
        world.mesh.triangles.len(),
        draws.chunks.len(),
        pvs.patch_runs_bytes()
    );
    let mut g = c.benchmark_group("frame_cpu");
    for view in ["default", "floor-mirror"] {
        let cam = scene.views[view].camera(1024, 768, scene.near);
        let vp = cam.view_projection_f64();
        let Lookup::Sets(sets, _) = pvs.lookup(scene, &cam) else { panic!("{view}'s eye is in a baked cell") };
        let draw_list = |plan: Plan| {
            let paths = mirror_paths(&mirrors, &cam, 1, plan, vp).unwrap();
            paths
                .iter()
                .map(|path| path_work(&draws, &mirrors, path, plan, vp, (1024, 768)).ranges.len())
                .sum::<usize>()
        };
        eprintln!(
            "{view}: {} direct clusters, overlay {} ranges, frustum {} ranges",
            sets.direct.len(),
            draw_list(Plan::Sets(&sets)),
            draw_list(Plan::Whole(RasterMode::Frustum))
        );
        g.bench_function(format!("kitchen/{view}/lookup"), |b| b.iter(|| pvs.lookup(scene, &cam)));
        g.bench_function(format!("kitchen/{view}/overlay-draw-list"), |b| b.iter(|| draw_list(Plan::Sets(&sets))));
        g.bench_function(format!("kitchen/{view}/overlay-occlusion-candidates"), |b| {
            b.iter(|| draw_list(Plan::OccludedSets(&sets)))
        });
        g.bench_function(format!("kitchen/{view}/frustum-draw-list"), |b| {
            b.iter(|| draw_list(Plan::Whole(RasterMode::Frustum)))
        });
    }
    g.finish();
}

criterion_group!(benches, walk, frame_cpu);
criterion_main!(benches);
