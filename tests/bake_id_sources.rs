//! The bake's two ID sources compute the same function: GPU ID buffers and one ray per pixel
//! centre through the same off-axis frusta (view-box faces) agree pixel for pixel, up to
//! edge/fill-rule differences.

mod common;

use mirrorvis::bake::{IdSource, RayIdSource};
use mirrorvis::compare::compare_frames;
use mirrorvis::geometry::OffAxisFrustum;
use mirrorvis::gpu::GpuContext;
use mirrorvis::gpu::IdPass;
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::{CellGrid, FACES};
use mirrorvis::tracer::Frame;

fn as_frame(ids: Vec<u32>, w: u32, h: u32) -> Frame {
    Frame { width: w, height: h, color: vec![glam::Vec3::ZERO; (w * h) as usize], ids: vec![ids] }
}

#[test]
fn gpu_and_ray_id_sources_agree_on_view_box_faces() {
    for scene in ["box-door", "paper-hall", "veach-ajar", "mirror-45"] {
        let w = common::world(scene);
        let grid = CellGrid::new(w.scene.view_region, w.scene.bake.cells);
        let res = 64;
        let mut frusta = Vec::new();
        for cell in [0, grid.cell_count() / 2, grid.cell_count() - 1] {
            let eye = grid.cell_bounds(cell).center();
            let b = grid.view_box(cell, 3.0);
            for f in FACES {
                let rect = f.rect(&b);
                let mut fr = OffAxisFrustum { eye, rect, width: res, height: res, near: 0.0 };
                fr.near = fr.plane_distance() * 1e-3;
                frusta.push(fr);
            }
        }
        let ctx = GpuContext::new().expect("a GPU adapter (mesa-vulkan-drivers)");
        let layout = MirrorLayout::new(&w.scene, 10, 5);
        let mut gpu = IdPass::new(ctx, &w, &layout).unwrap();
        let mut ray = RayIdSource::new(&w, layout);
        let a = gpu.render_batch(&frusta).unwrap();
        let b = ray.render_batch(&frusta).unwrap();
        let (mut mismatched, mut unexplained, mut pixels) = (0, 0, 0);
        for (ga, rb) in a.into_iter().zip(b) {
            let c = compare_frames(&as_frame(rb, res, res), &as_frame(ga, res, res)).unwrap();
            mismatched += c.layers[0].mismatched;
            unexplained += c.layers[0].unexplained;
            pixels += c.layers[0].pixels;
        }
        let rate = unexplained as f64 / pixels as f64;
        println!(
            "{scene}: {} faces, {pixels} pixels: mismatch {:.2e}, unexplained {rate:.2e}",
            frusta.len(),
            mismatched as f64 / pixels as f64
        );
        assert!(rate <= 1e-3, "{scene}: unexplained {rate}");
    }
}
