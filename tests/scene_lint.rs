//! `scene --lint` on a scene with injected faults (a duplicated floor, a quad with one vertex off
//! its plane), on a clean bundled scene, and its exit code for CI.

mod common;

use mirrorvis::scene::lint::{lint, LintKind};

/// Floor (1), its duplicate on separate vertices (2), a wall quad with a vertex 0.1 off its
/// plane (3), a clean back wall (4).
const OBJ: &str = "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n\
v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n\
v -1 0 -2\nv 1 0 -2\nv 1 2 -2.1\nv -1 2 -2\n\
v -1 0 -3\nv 1 0 -3\nv 1 2 -3\nv -1 2 -3\n\
f 1 2 3 4\nf 5 6 7 8\nf 9 10 11 12\nf 13 14 15 16\n";

const MANIFEST: &str = "name = \"faulty\"\n[geometry]\nobj = \"faulty.obj\"\n[[lights]]\nposition = [0, 3, 0]\nintensity = [1, 1, 1]\n[view_region]\nmin = [-0.5, 0.5, -0.5]\nmax = [0.5, 1.5, 0.5]\n";

#[test]
fn finds_injected_duplicates_and_an_off_plane_vertex() {
    let (_dir, p) = common::temp_scene(MANIFEST, &[("faulty.obj", OBJ)]);
    let scene = mirrorvis::scene::load_scene(&p).unwrap();
    let r = lint(&scene);
    let overlaps: Vec<_> = r.findings.iter().filter(|f| f.kind == LintKind::CoplanarOverlap).collect();
    assert_eq!(overlaps.len(), 1, "{:?}", r.findings);
    assert_eq!(overlaps[0].polygons, [1, 2]);
    assert!((overlaps[0].area.unwrap() - 4.0).abs() < 1e-6, "the 2 x 2 floor overlaps wholly: {:?}", overlaps[0]);
    let bent: Vec<_> = r.findings.iter().filter(|f| f.kind == LintKind::NonPlanar).collect();
    assert_eq!(bent.len(), 1);
    assert_eq!(bent[0].polygons, [3]);
    assert_eq!(r.suggested_hide_polygons, [2], "hide the later duplicate");
    assert!(r.suggestions[0].contains("hide_polygons = [2]"), "{:?}", r.suggestions);
    assert_eq!(r.problems, 2);
    // The CLI fails for CI and prints the fix.
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_mirrorvis")).args(["scene", "--lint"]).arg(&p).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("coplanar-overlap") && text.contains("hide_polygons = [2]"), "{text}");
}

#[test]
fn a_clean_scene_passes_and_hiding_the_duplicate_fixes_the_faulty_one() {
    let clean = mirrorvis::scene::load_scene(&common::manifest("two-mirrors")).unwrap();
    let r = lint(&clean);
    assert_eq!(r.problems, 0, "{:?}", r.findings);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mirrorvis"))
        .args(["scene", "--lint"])
        .arg(common::manifest("two-mirrors"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    // The suggested fix applied: the overlap is gone, the bent quad remains.
    let fixed = MANIFEST.replace("obj = \"faulty.obj\"\n", "obj = \"faulty.obj\"\nhide_polygons = [2]\n");
    let (_dir, p) = common::temp_scene(&fixed, &[("faulty.obj", OBJ)]);
    let r = lint(&mirrorvis::scene::load_scene(&p).unwrap());
    assert_eq!(r.count(LintKind::CoplanarOverlap), 0);
    assert_eq!(r.count(LintKind::NonPlanar), 1);
}

/// The repository's real scenes have real duplicates (issue 13: ties in staircase2 and
/// veach-ajar's raster frames), and the lint finds them.
#[test]
fn reports_the_bundled_scenes_duplicates() {
    for name in ["staircase2", "veach-ajar"] {
        let r = lint(&mirrorvis::scene::load_scene(&common::manifest(name)).unwrap());
        assert!(r.count(LintKind::CoplanarOverlap) > 100, "{name}: {}", r.count(LintKind::CoplanarOverlap));
        assert!(r.seconds < 5.0, "{name}: {:.2} s", r.seconds);
    }
}
