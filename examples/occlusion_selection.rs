//! The occlusion test's GPU cost at rest: FRAMES `occlusion` frames at each of the kitchen's
//! `default` and `cabinets` views (the history of the frames before), without and with the
//! per-triangle depth test in turn, with the median selection time (`select_seconds`: classify,
//! scan and copy), pyramid time and GPU time, the candidates (clusters after frustum culling),
//! the triangles phase 2 tested one by one and those of the clusters drawn from, and the triangles
//! submitted; first, how many of the scene's chunks hold more triangles than a mask's 128, which
//! the test cuts into runs (benches/README.md, "Occlusion per triangle" and "The selection's lane
//! loads").
//! `cargo run --release --example occlusion_selection -- SCENE.toml [FRAMES] [WxH]`
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::{PrepareOptions, World};

#[derive(Default)]
struct Figures {
    select_ms: Vec<f64>,
    pyramid_ms: Vec<f64>,
    gpu_ms: Vec<f64>,
    of_clusters: u64,
    tested: u64,
    candidates: u64,
    submitted: u64,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let manifest = std::path::PathBuf::from(&args[1]);
    let frames: usize = args.get(2).map_or(20, |n| n.parse().expect("FRAMES"));
    let (w, h) = args.get(3).map_or((320, 240), |s| mirrorvis::cli::parse::parse_size(s).expect("WxH"));
    let world = World::load(&manifest, &PrepareOptions::default()).expect("scene");
    let mut r = Renderer::new(GpuContext::new().expect("adapter"), &world).expect("renderer");
    let chunks = &r.scene.draws.chunks;
    let most = mirrorvis::gpu::frame::occlusion::RUN_TRIANGLES as u64;
    let large: Vec<u64> = chunks.iter().map(|c| c.index_count as u64 / 3).filter(|&t| t > most).collect();
    println!(
        "{}: {} of {} chunks hold more than {most} triangles, {} triangles of {}",
        world.scene.name,
        large.len(),
        chunks.len(),
        large.iter().sum::<u64>(),
        r.scene.triangle_count
    );
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (name, view) in world.scene.views.iter().filter(|(n, _)| ["default", "cabinets"].contains(&n.as_str())) {
        let cam = view.camera(w, h, world.scene.near);
        // Without and with the per-triangle depth test, frame by frame (each with its own
        // history: two frames of warm-up after each switch).
        let mut figures = [Figures::default(), Figures::default()];
        for _ in 0..frames.max(1) {
            for (depth, fig) in figures.iter_mut().enumerate() {
                r.occlusion_triangle_depth = depth == 1;
                r.reset_occlusion_history();
                let mut f = r.draw(&cam, 1, RasterMode::Occlusion).expect("frame");
                for _ in 0..2 {
                    f = r.draw(&cam, 1, RasterMode::Occlusion).expect("frame");
                }
                let o = f.occlusion.as_ref().expect("an occlusion frame");
                fig.select_ms.push(o.select_seconds.unwrap_or(0.0) * 1e3);
                fig.pyramid_ms.push(o.pyramid_seconds.unwrap_or(0.0) * 1e3);
                fig.gpu_ms.push(f.gpu_seconds.unwrap_or(0.0) * 1e3);
                fig.of_clusters = o.levels.iter().map(|l| l.triangles_of_clusters).sum();
                fig.tested = o.levels.iter().map(|l| l.triangles_tested).sum();
                fig.submitted = f.triangles_direct + f.triangles_reflected;
                fig.candidates = o.levels.iter().map(|l| l.candidates).sum();
            }
        }
        for (depth, fig) in figures.into_iter().enumerate() {
            println!(
                "{name} ({}): selection median {:.1} ms, pyramid {:.1} ms, GPU {:.1} ms; {} candidates, {} triangles tested one by one, {} in the clusters drawn, {} submitted",
                ["coverage", "coverage + triangle depth"][depth],
                median(fig.select_ms),
                median(fig.pyramid_ms),
                median(fig.gpu_ms),
                fig.candidates,
                fig.tested,
                fig.of_clusters,
                fig.submitted
            );
        }
    }
}
