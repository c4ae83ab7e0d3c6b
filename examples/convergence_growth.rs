//! How much a view cell's face sets still grow with more eye points (the evidence behind the
//! bake's relative convergence rule): paper-hall, paper preset, ray source; cells 0, 44 and 55
//! baked at exactly 8 … 64 eye points; per face, the share of entries the last step added.
//! `cargo run --release --example convergence_growth`.

use mirrorvis::bake::{bake_cell, RayIdSource};
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::{BakeParams, CellGrid, Preset};
use mirrorvis::{PrepareOptions, World};

fn main() {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&manifest, &PrepareOptions::default()).expect("paper-hall loads");
    let mut params = BakeParams::for_scene(Preset::Paper, &world.scene);
    let layout = MirrorLayout::new(&world.scene, params.mirror_grid, params.patch_grid);
    let grid = CellGrid::new(world.scene.view_region, params.cells);
    let mut source = RayIdSource::new(&world, layout);
    let g2 = (params.face_grid * params.face_grid) as usize;
    for cell in [0usize, 44, 55] {
        let mut previous = [0u64; 6];
        for samples in [8u32, 16, 24, 32, 48, 64] {
            (params.min_samples, params.max_samples) = (samples, samples);
            let pvs = bake_cell(&mut source, &world, &layout, &grid, cell, &params, None).expect("bake").pvs;
            let entries: Vec<u64> = (0..6)
                .map(|f| {
                    (f * g2..(f + 1) * g2).map(|k| pvs.patches[k].len() + pvs.beams.get(k).map_or(0, |b| b.len())).sum()
                })
                .collect();
            let growth: Vec<String> = entries
                .iter()
                .zip(previous)
                .map(|(&e, p)| format!("{:5.1} %", 100.0 * (e - p.min(e)) as f64 / e.max(1) as f64))
                .collect();
            println!(
                "cell {cell:>2}, {samples:>2} eye points: entries per face {entries:?}; added by the last step {}",
                growth.join(" ")
            );
            previous.copy_from_slice(&entries);
        }
    }
}
