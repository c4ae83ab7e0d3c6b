//! The command line end to end: exit codes, messages, output files.

mod common;

use std::process::Command;

fn mirrorvis() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mirrorvis"));
    c.env("MIRRORVIS_CACHE_DIR", std::env::temp_dir().join("mirrorvis-test-cache"));
    c
}

#[test]
fn scene_json_lists_mirrors_with_planes_and_polygon_ids() {
    let out = mirrorvis().args(["scene", "--json"]).arg(common::manifest("paper-hall")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["polygons"], 23_872);
    let mirrors = v["mirrors"].as_array().unwrap();
    assert_eq!(mirrors.len(), 2);
    let floor = mirrors.iter().find(|m| m["name"] == "floor").unwrap();
    assert!((floor["reflectance"].as_f64().unwrap() - 0.18).abs() < 1e-6);
    assert_eq!(floor["plane"]["normal"], serde_json::json!([0.0, 1.0, 0.0]));
    assert_eq!(floor["polygon_ids"].as_array().unwrap().len(), 64);
    let wall = mirrors.iter().find(|m| m["name"] == "wall").unwrap();
    assert!((wall["reflectance"].as_f64().unwrap() - 0.85).abs() < 1e-6);
}

#[test]
fn export_obj_round_trips_polygon_ids() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("out.obj");
    let out = mirrorvis().args(["scene"]).arg(common::manifest("cornell_box_like_missing")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let out = mirrorvis().arg("scene").arg(common::manifest("CornellBox-Mirror")).arg("--export-obj").arg(&obj).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Reload the export with a plain manifest and compare polygon by polygon.
    std::fs::write(dir.path().join("scene.toml"), "name = \"re\"\n[geometry]\nobj = \"out.obj\"\n").unwrap();
    let a = mirrorvis::scene::load_scene(&common::manifest("CornellBox-Mirror")).unwrap();
    let b = mirrorvis::scene::load_scene(&dir.path().join("scene.toml")).unwrap();
    assert_eq!(a.polygon_count(), b.polygon_count());
    for id in a.polygon_ids() {
        let pa: Vec<_> = a.polygon_points(id).collect();
        let pb: Vec<_> = b.polygon_points(id).collect();
        assert_eq!(pa, pb, "polygon {}", id.0);
        assert_eq!(a.materials[a.polygon_material[id.index()] as usize].name, b.materials[b.polygon_material[id.index()] as usize].name);
    }
}

#[test]
fn trace_writes_frame_files_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    let out = mirrorvis()
        .args(["trace", "--view", "front", "--size", "64x48", "--depth", "2", "--out"])
        .arg(dir.path())
        .arg(common::manifest("mirror-45"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["color.exr", "color.png", "ids.exr", "stats.json"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let frame = mirrorvis::output::read_frame(dir.path()).unwrap();
    assert_eq!((frame.width, frame.height, frame.ids.len()), (64, 48, 3));
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("stats.json")).unwrap()).unwrap();
    assert!(stats["trace"]["rays"].as_u64().unwrap() >= 64 * 48);
    assert!(stats["trace"]["mrays_per_second"].as_f64().unwrap() > 0.0);
    assert_eq!(stats["layers"][1]["layer"], 1);
}

#[test]
fn bad_invocations_fail_cleanly() {
    let cases: &[(&[&str], &str)] = &[
        (&["trace", "--view", "nope", "--out", "/tmp/x"], "no view named 'nope'"),
        (&["trace", "--eye", "0,0,4", "--target", "0,0,4", "--out", "/tmp/x"], "target equals eye"),
        (&["trace", "--eye", "0,nan,4", "--target", "0,0,0", "--out", "/tmp/x"], "--eye"),
        (&["trace", "--view", "front", "--size", "10", "--out", "/tmp/x"], "--size"),
    ];
    for (args, msg) in cases {
        let out = mirrorvis().args(*args).arg(common::manifest("mirror-45")).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = mirrorvis().args(["trace"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}
