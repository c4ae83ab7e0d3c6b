//! Results must not depend on the thread count (ARCHITECTURE.md: sampling is seeded per chunk):
//! a bake's bytes and a traced frame's ids and colours with 1 and with 2 worker threads. Each
//! run is installed in its own rayon pool, which is what `RAYON_NUM_THREADS` sets for the
//! global one (that variable is read once per process, so it cannot vary within a test).

mod common;

use mirrorvis::bake::{bake_with, SourceChoice};
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::tracer::trace_frame;

fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(f)
}

#[test]
fn bake_bytes_do_not_depend_on_the_thread_count() {
    let world = common::world("two-mirrors");
    let params = BakeParams::for_scene(Preset::Fast, &world.scene);
    let bake = |n| with_threads(n, || bake_with(&world, &params, SourceChoice::Ray, false).unwrap().0.encode());
    let (one, two) = (bake(1), bake(2));
    assert!(one.len() > 100, "an empty bake proves nothing");
    assert!(one == two, "the bake's bytes differ between 1 and 2 threads");
}

#[test]
fn traced_frames_do_not_depend_on_the_thread_count() {
    for (scene, view, depth) in [("two-mirrors", "oblique", 3), ("staircase2", "default", 1)] {
        let world = common::world(scene);
        let cam = world.scene.views[view].camera(160, 120, world.scene.near);
        let trace = |n| with_threads(n, || trace_frame(&world, &cam, depth).0);
        let (one, two) = (trace(1), trace(2));
        assert!(one.ids[0].iter().any(|&id| id != 0), "{scene}: nothing hit");
        assert_eq!(one.ids, two.ids, "{scene} / {view}: ids differ between 1 and 2 threads");
        assert!(one.color == two.color, "{scene} / {view}: colours differ between 1 and 2 threads");
    }
}
