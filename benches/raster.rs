//! GPU raster frames on paper-hall at 1024×768: brute force against frustum culling (frame
//! time without readback; triangles drawn are printed). `cargo bench --bench raster`.

use criterion::{criterion_group, criterion_main, Criterion};
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::{PrepareOptions, World};

fn raster(c: &mut Criterion) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&p, &PrepareOptions { cache_dir: None, ..Default::default() }).expect("scene loads");
    let ctx = GpuContext::new().expect("a GPU adapter (mesa-vulkan-drivers)");
    eprintln!("adapter: {} ({})", ctx.report.name, ctx.report.backend);
    let mut r = Renderer::new(ctx, &world).unwrap();
    let mut g = c.benchmark_group("raster_frame");
    g.sample_size(10);
    for view in ["library", "hall-wall", "mirror-close"] {
        let v = &world.scene.views[view];
        let cam = v.camera(1024, 768, world.scene.near);
        for mode in [RasterMode::Brute, RasterMode::Frustum] {
            let s = r.draw(&cam, 3, mode).unwrap();
            eprintln!(
                "{view} {mode:?}: {} direct + {} reflected triangles, {} mirror paths, {} draw calls",
                s.triangles_direct, s.triangles_reflected, s.mirror_paths, s.draw_calls
            );
            g.bench_function(format!("paper-hall/{view}/{mode:?}/1024x768/depth3"), |b| {
                b.iter(|| r.draw(&cam, 3, mode).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, raster);
criterion_main!(benches);
