//! Frame-time probe for A/B comparisons of raster changes: on paper-hall, the wall time of a
//! frame that draws nothing, then overlay / frustum / brute frames (median of 31 after a warm-up,
//! with the PVS lookup's CPU time) for three views. Run it alternately with the two builds being
//! compared: the machine's noise is larger than most single changes.
//! `cargo run --release --example frame_probe -- DB [WxH]` (DB: a paper-hall PVS database).

use mirrorvis::gpu::{GpuContext, Renderer, VisibleSet};
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};
use mirrorvis::{PrepareOptions, World};

fn main() {
    let mut args = std::env::args().skip(1);
    let db = args.next().expect("usage: frame_probe DB [WxH]");
    let (w, h) = args.next().map_or((1024, 768), |s| mirrorvis::cli::parse::parse_size(&s).expect("a size WxH"));
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&manifest, &PrepareOptions::default()).expect("paper-hall loads");
    let pvs = PvsRuntime::load(&world.scene, std::path::Path::new(&db)).expect("the database loads");
    let renderer = Renderer::new(GpuContext::new().expect("a GPU adapter"), &world).expect("the raster core");
    let mut walk = WalkRenderer::new(&world, renderer, Some(pvs));
    let camera = |name: &str| world.scene.views[name].camera(w, h, world.scene.near);
    let mut empty: Vec<f64> = (0..31)
        .map(|_| {
            walk.renderer.draw_visible(&camera("library"), 1, &VisibleSet::default()).expect("frame").wall_seconds * 1e3
        })
        .collect();
    empty.sort_by(f64::total_cmp);
    println!("{w}×{h}: a frame that draws nothing {:.2} ms", empty[15]);
    for name in ["library", "hall-wall", "mirror-close"] {
        let mut line = format!("{name:>13}");
        for mode in [FrameMode::Overlay, FrameMode::Frustum, FrameMode::Brute] {
            let s = walk.timed_draw(&camera(name), 1, mode, 31).expect("frame");
            line += &format!("  {mode:?} {:5.1} ms", s.frame_seconds * 1e3);
            if mode == FrameMode::Overlay {
                line += &format!(" (lookup {:.2} ms)", s.cpu_cull_seconds * 1e3);
            }
        }
        println!("{line}");
    }
}
