//! The occlusion test's GPU cost at rest: FRAMES `occlusion` frames at each of the kitchen's
//! `default` and `cabinets` views (the history of the frames before), without and with the
//! per-triangle depth test in turn, with the median selection time (`select_seconds`: classify,
//! scan and copy) and GPU time, and the triangles submitted (benches/README.md).
//! `cargo run --release --example occlusion_selection -- SCENE.toml [FRAMES] [WxH]`
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::{PrepareOptions, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let manifest = std::path::PathBuf::from(&args[1]);
    let frames: usize = args.get(2).map_or(20, |n| n.parse().expect("FRAMES"));
    let (w, h) = args.get(3).map_or((320, 240), |s| {
        let (a, b) = s.split_once('x').expect("WxH");
        (a.parse().expect("width"), b.parse().expect("height"))
    });
    let world = World::load(&manifest, &PrepareOptions::default()).expect("scene");
    let mut r = Renderer::new(GpuContext::new().expect("adapter"), &world).expect("renderer");
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (name, view) in world.scene.views.iter().filter(|(n, _)| ["default", "cabinets"].contains(&n.as_str())) {
        let cam = view.camera(w, h, world.scene.near);
        // Without and with the per-triangle depth test, frame by frame (each with its own
        // history: two frames of warm-up after each switch).
        let mut figures = [(Vec::new(), Vec::new(), 0), (Vec::new(), Vec::new(), 0)];
        for _ in 0..frames.max(1) {
            for (depth, (select, gpu, triangles)) in figures.iter_mut().enumerate() {
                r.occlusion_triangle_depth = depth == 1;
                r.reset_occlusion_history();
                let mut f = r.draw(&cam, 1, RasterMode::Occlusion).expect("frame");
                for _ in 0..2 {
                    f = r.draw(&cam, 1, RasterMode::Occlusion).expect("frame");
                }
                select.push(f.occlusion.as_ref().and_then(|o| o.select_seconds).unwrap_or(0.0) * 1e3);
                gpu.push(f.gpu_seconds.unwrap_or(0.0) * 1e3);
                *triangles = f.triangles_direct + f.triangles_reflected;
            }
        }
        for (depth, (select, gpu, triangles)) in figures.into_iter().enumerate() {
            println!(
                "{name} ({}): selection median {:.1} ms, GPU median {:.1} ms, {triangles} triangles",
                ["coverage", "coverage + triangle depth"][depth],
                median(select),
                median(gpu)
            );
        }
    }
}
