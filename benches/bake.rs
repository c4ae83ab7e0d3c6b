//! The bake on paper-hall: renders/s of the GPU and the ray ID sources on view-box faces, and
//! seconds per cell (map F) and per mirror (map G) with the fast preset.
//! `cargo bench --bench bake`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mirrorvis::bake::{bake_cell, bake_mirror, IdSource, RayIdSource};
use mirrorvis::geometry::OffAxisFrustum;
use mirrorvis::gpu::GpuContext;
use mirrorvis::gpu::IdPass;
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::{BakeParams, CellGrid, Preset, FACES};
use mirrorvis::{PrepareOptions, World};

fn bake(c: &mut Criterion) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&p, &PrepareOptions { cache_dir: None, ..Default::default() }).expect("scene loads");
    let b = world.scene.bake;
    let params = BakeParams::preset(Preset::Paper, b.cells, b.face_grid, b.mirror_grid, b.patch_grid);
    let layout = MirrorLayout::new(&world.scene, params.mirror_grid, params.patch_grid);
    let grid = CellGrid::new(world.scene.view_region, params.cells);
    let cell = grid.locate(world.scene.views["hall-wall"].eye).expect("the view is in the region");
    let vbox = grid.view_box(cell, params.box_scale);
    let eye = grid.cell_bounds(cell).center();
    let frusta: Vec<OffAxisFrustum> = (0..4)
        .flat_map(|_| {
            FACES.iter().map(|f| OffAxisFrustum {
                eye,
                rect: f.rect(&vbox),
                width: params.face_res,
                height: params.face_res,
                near: world.scene.near,
                jitter: glam::Vec2::ZERO,
            })
        })
        .collect();
    let mut gpu = IdPass::new(GpuContext::new().expect("a GPU adapter"), &world, &layout).unwrap();
    let mut ray = RayIdSource::new(&world, layout);
    gpu.render_batch(&frusta).unwrap();
    println!(
        "GPU ID source: {} triangles per 80 × 80 render after face-frustum culling",
        gpu.triangles_drawn() / frusta.len() as u64
    );
    let mut g = c.benchmark_group("bake");
    g.sample_size(10);
    g.throughput(Throughput::Elements(frusta.len() as u64));
    g.bench_function("paper-hall/face_renders/gpu/80x80", |bch| bch.iter(|| gpu.render_batch(&frusta).unwrap()));
    g.bench_function("paper-hall/face_renders/ray/80x80", |bch| bch.iter(|| ray.render_batch(&frusta).unwrap()));
    let fast = BakeParams::preset(Preset::Fast, b.cells, b.face_grid, b.mirror_grid, b.patch_grid);
    g.throughput(Throughput::Elements(1));
    g.bench_function("paper-hall/cell_F/ray/fast", |bch| {
        bch.iter(|| bake_cell(&mut ray, &world, &layout, &grid, cell, &fast, None).unwrap())
    });
    g.bench_function("paper-hall/mirror_G/ray/fast/wall", |bch| {
        bch.iter(|| bake_mirror(&mut ray, &world, &layout, 1, &fast, fast.mirror_max_samples()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bake);
criterion_main!(benches);
