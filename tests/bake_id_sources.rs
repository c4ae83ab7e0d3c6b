//! The bake's two ID sources compute the same function: GPU ID buffers and one ray per pixel
//! centre through the same off-axis frusta (view-box faces) agree pixel for pixel, up to
//! edge/fill-rule differences.

mod common;

use mirrorvis::bake::refine::refine;
use mirrorvis::bake::{IdSource, RayIdSource};
use mirrorvis::compare::compare_frames;
use mirrorvis::geometry::OffAxisFrustum;
use mirrorvis::gpu::GpuContext;
use mirrorvis::gpu::IdPass;
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::params::ACCURATE_REFINE;
use mirrorvis::pvs::{CellGrid, FACES};
use mirrorvis::scene::NO_MIRROR;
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
        // The middle cell's faces jittered (the bake's texel jitter): the GPU's shifted clip
        // matrix must sample the points the shifted rays do.
        for (k, cell) in [0, grid.cell_count() / 2, grid.cell_count() - 1].into_iter().enumerate() {
            let eye = grid.cell_bounds(cell).center();
            let b = grid.view_box(cell, 3.0);
            let jitter = if k == 1 { glam::Vec2::new(0.31, -0.42) } else { glam::Vec2::ZERO };
            for f in FACES {
                let rect = f.rect(&b);
                let mut fr = OffAxisFrustum { eye, rect, width: res, height: res, near: 0.0, jitter };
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
        // With the accurate preset's refinement the sets each source's images give (ids of the
        // image and of its sub-texel rays, per face) agree too: the refinement rays are the
        // tracer's for both, so only the images' edge pixels can differ.
        let (mut refined_differ, mut refined_total) = (0usize, 0usize);
        for ((ga, rb), f) in a.iter().zip(&b).zip(&frusta) {
            let set = |img: &[u32]| {
                let mut s: std::collections::BTreeSet<u32> = img.iter().copied().filter(|&id| id != 0).collect();
                s.extend(refine(&w, &layout, NO_MIRROR, f, img, None, ACCURATE_REFINE).iter().map(|x| x.id));
                s
            };
            let (sg, sr) = (set(ga), set(rb));
            refined_differ += sg.symmetric_difference(&sr).count();
            refined_total += sg.union(&sr).count();
        }
        let refined_rate = refined_differ as f64 / refined_total.max(1) as f64;
        println!("{scene}: refined face sets differ in {refined_differ} of {refined_total} ids ({refined_rate:.2e})");
        // Measured: 0 on box-door, paper-hall and mirror-45, 7.0e-3 (6 of 855) on veach-ajar.
        assert!(refined_rate <= 2e-2, "{scene}: refined sets differ in {refined_rate}");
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

/// A masked render is the full render on the texels the mask marks and 0 elsewhere, for both
/// sources (the ray source traces only the marked texels, the GPU clears the rest).
#[test]
fn masked_renders_keep_exactly_the_marked_texels() {
    let w = common::world("box-door");
    let grid = CellGrid::new(w.scene.view_region, w.scene.bake.cells);
    let res = 32;
    let cell = grid.cell_count() / 2;
    let b = grid.view_box(cell, 3.0);
    let frusta: Vec<OffAxisFrustum> = FACES
        .iter()
        .map(|f| {
            let eye = grid.cell_bounds(cell).center();
            let mut fr =
                OffAxisFrustum { eye, rect: f.rect(&b), width: res, height: res, near: 0.0, jitter: glam::Vec2::ZERO };
            fr.near = fr.plane_distance() * 1e-3;
            fr
        })
        .collect();
    // A checkerboard of 8 × 8 blocks on even faces, everything on odd ones.
    let masks: Vec<Option<Vec<bool>>> = (0..frusta.len())
        .map(|f| (f % 2 == 0).then(|| (0..res * res).map(|p| ((p % res) / 8 + (p / res) / 8) % 2 == 0).collect()))
        .collect();
    let layout = MirrorLayout::new(&w.scene, 10, 5);
    let mut gpu = IdPass::new(GpuContext::new().expect("a GPU adapter (mesa-vulkan-drivers)"), &w, &layout).unwrap();
    let mut ray = RayIdSource::new(&w, layout);
    let sources: [&mut dyn IdSource; 2] = [&mut gpu, &mut ray];
    for source in sources {
        let full = source.render_batch(&frusta).unwrap();
        let masked = source.render_batch_masked(&frusta, &masks).unwrap();
        let mut kept = 0;
        for ((full, masked), mask) in full.iter().zip(&masked).zip(&masks) {
            for (p, (&a, &m)) in full.iter().zip(masked).enumerate() {
                let on = mask.as_ref().is_none_or(|m| m[p]);
                assert_eq!(m, if on { a } else { 0 }, "{:?} texel {p}", source.name());
                kept += (on && a != 0) as usize;
            }
        }
        assert!(kept > 1000, "{:?}: only {kept} non-empty marked texels: the check would be empty", source.name());
    }
}
