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
    let out = mirrorvis()
        .arg("scene")
        .arg(common::manifest("CornellBox-Mirror"))
        .arg("--export-obj")
        .arg(&obj)
        .output()
        .unwrap();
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
        assert_eq!(
            a.materials[a.polygon_material[id.index()] as usize].name,
            b.materials[b.polygon_material[id.index()] as usize].name
        );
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
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("stats.json")).unwrap()).unwrap();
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

#[test]
fn render_without_an_adapter_names_the_driver_package() {
    let dir = tempfile::tempdir().unwrap();
    // No Metal on Linux: the environment asks for a backend that has no adapter here.
    let out = mirrorvis()
        .env("WGPU_BACKEND", "metal")
        .args(["render", "--view", "front", "--size", "32x24", "--out"])
        .arg(dir.path())
        .arg(common::manifest("mirror-45"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no GPU adapter") && err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn render_and_compare_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let (t, r, d) = (dir.path().join("t"), dir.path().join("r"), dir.path().join("diff"));
    let m = common::manifest("two-mirrors");
    assert!(mirrorvis()
        .args(["trace", "--view", "oblique", "--size", "96x64", "--depth", "2", "--out"])
        .arg(&t)
        .arg(&m)
        .status()
        .unwrap()
        .success());
    let out = mirrorvis()
        .args(["render", "--view", "oblique", "--size", "96x64", "--depth", "2", "--mode", "frustum", "--out"])
        .arg(&r)
        .arg(&m)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("stats.json")).unwrap()).unwrap();
    assert!(stats["adapter"]["name"].as_str().unwrap().len() > 1);
    assert!(stats["frame"]["raster"]["triangles_reflected"].as_u64().unwrap() > 0);
    assert!(stats["frame"]["polygons_reflected"].as_u64().unwrap() > 0);
    let json = dir.path().join("c.json");
    let out =
        mirrorvis().arg("compare").arg(&t).arg(&r).arg("--json").arg(&json).arg("--diff").arg(&d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(c["layers"].as_array().unwrap().len(), 3);
    assert!(c["layers"][0]["unexplained_rate"].as_f64().unwrap() <= 1e-3);
    for f in ["difference.png", "ids-difference-layer0.png", "ids-difference-layer2.png"] {
        assert!(d.join(f).is_file(), "{f}");
    }
    // With the scene, every mismatch is classified with the camera the trace recorded: none is
    // real, and the gate passes.
    let out = mirrorvis()
        .arg("compare")
        .arg(&t)
        .arg(&r)
        .arg("--scene")
        .arg(&m)
        .args(["--max-real-rate", "0", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let layers = c["classes"]["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 3);
    assert!(layers.iter().all(|l| l["real"] == 0 && l["pixels"] == 96 * 64), "{layers:?}");
    // Another view's frame against this trace: real pixels, and the gate fails.
    let other = dir.path().join("other");
    assert!(mirrorvis()
        .args(["render", "--view", "down-the-corridor", "--size", "96x64", "--depth", "2", "--out"])
        .arg(&other)
        .arg(&m)
        .status()
        .unwrap()
        .success());
    let out = mirrorvis()
        .arg("compare")
        .arg(&t)
        .arg(&other)
        .arg("--scene")
        .arg(&m)
        .args(["--max-real-rate", "0.01"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    // A missing frame folder is named.
    let out = mirrorvis().arg("compare").arg(dir.path().join("nope")).arg(&r).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
}

#[test]
fn bake_and_inspect_and_reject_a_corrupted_or_stale_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("bd.pvs");
    let m = common::manifest("box-door");
    let out =
        mirrorvis().args(["bake", "--preset", "fast", "--source", "ray", "--out"]).arg(&db).arg(&m).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("bd.pvs.json")).unwrap()).unwrap();
    assert_eq!(report["cells"], 4);
    assert!(report["renders_per_second"].as_f64().unwrap() > 0.0);
    let out = mirrorvis().arg("inspect").arg(&db).arg("--manifest").arg(&m).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("samples"));
    // Stale: checked against another scene.
    let out =
        mirrorvis().arg("inspect").arg(&db).arg("--manifest").arg(common::manifest("mirror-45")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("stale"));
    // Corrupted: one flipped byte in the middle.
    let mut bytes = std::fs::read(&db).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0x40;
    std::fs::write(&db, &bytes).unwrap();
    let out = mirrorvis().arg("inspect").arg(&db).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("bd.pvs") && (err.contains("checksum") || err.contains("FMAP")), "{err}");
    assert!(!err.contains("panicked"));
}

#[test]
fn bake_then_overlay_render_walk_and_table1() {
    let dir = tempfile::tempdir().unwrap();
    let m = common::manifest("two-mirrors");
    let db = dir.path().join("two.pvs");
    let ok = |out: std::process::Output| assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    ok(mirrorvis().args(["bake", "--preset", "fast", "--source", "ray", "--out"]).arg(&db).arg(&m).output().unwrap());
    // Overlay without a database: a clear error, not a panic.
    let out = mirrorvis()
        .args(["render", "--view", "oblique", "--size", "64x48", "--mode", "overlay", "--out"])
        .arg(dir.path().join("x"))
        .arg(&m)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pvs"));
    let r = dir.path().join("overlay");
    ok(mirrorvis()
        .args(["render", "--view", "oblique", "--size", "64x48", "--depth", "1", "--mode", "overlay", "--pvs"])
        .arg(&db)
        .arg("--out")
        .arg(&r)
        .arg(&m)
        .output()
        .unwrap());
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["frame"]["mode"], "overlay");
    assert!(stats["frame"]["pvs"]["polygons_direct"].as_u64().unwrap() > 0);
    let w = dir.path().join("walk");
    ok(mirrorvis()
        .args(["walk", "--path", "down", "--size", "64x48", "--pvs"])
        .arg(&db)
        .arg("--out")
        .arg(&w)
        .arg(&m)
        .output()
        .unwrap());
    for f in ["frames/frame_0000.png", "frames/frame_0005.png", "stats.csv", "stats.json", "contact.png"] {
        assert!(w.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(w.join("stats.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6, "{csv}");
    // Every frame's CPU is reported apart from its GPU time, and is positive.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let cpu = header.iter().position(|&c| c == "cpu_ms").expect("a cpu_ms column");
    assert!(header.contains(&"gpu_ms") && header.contains(&"upload_bytes"), "{csv}");
    for line in csv.lines().skip(1) {
        let ms: f64 = line.split(',').nth(cpu).unwrap().parse().unwrap();
        assert!(ms > 0.0 && ms.is_finite(), "{line}");
    }
    let out = mirrorvis()
        .args(["walk", "--path", "nowhere", "--pvs"])
        .arg(&db)
        .arg("--out")
        .arg(&w)
        .arg(&m)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("paths: down"));
    let t = dir.path().join("t1");
    ok(mirrorvis()
        .args(["table1", "--size", "64x48", "--repeats", "1", "--pvs"])
        .arg(&db)
        .arg("--out")
        .arg(&t)
        .arg(&m)
        .output()
        .unwrap());
    let t1: serde_json::Value = serde_json::from_slice(&std::fs::read(t.join("table1.json")).unwrap()).unwrap();
    assert_eq!(t1["rows"].as_array().unwrap().len(), 2);
    assert!(
        t1["rows"][0]["brute"]["polygons_drawn"].as_u64().unwrap()
            >= t1["rows"][0]["overlay"]["polygons_drawn"].as_u64().unwrap()
    );
    // verify: the summary keys a CI puts thresholds on, and a threshold that fails the run.
    let j = dir.path().join("verify.json");
    let rep = dir.path().join("verify-report");
    ok(mirrorvis()
        .args([
            "verify",
            "--views",
            "2",
            "--size",
            "64x48",
            "--set-samples",
            "8",
            "--rays-per-beam",
            "512",
            "--repeats",
            "1",
            "--pvs",
        ])
        .arg(&db)
        .arg("--json")
        .arg(&j)
        .arg("--report")
        .arg(&rep)
        .arg(&m)
        .output()
        .unwrap());
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert_eq!(md.matches("](views/").count(), 3, "{md}");
    assert!(std::fs::read_dir(rep.join("views")).unwrap().count() == 3);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap();
    for key in [
        "pvs_pixel_error",
        "set_miss_rate",
        "mirror_set_miss_rate",
        "overestimation",
        "unexplained_mismatch_rate",
        "flip_mean",
        "speedup_vs_brute",
        "speedup_vs_frustum",
        "views",
        "bake_seconds",
    ] {
        assert!(v["summary"][key].is_number(), "{key}: {}", v["summary"]);
    }
    assert_eq!(v["summary"]["views"], 4);
    assert_eq!(v["direct_sets"].as_array().unwrap().len(), 8);
    let out = mirrorvis()
        .args([
            "verify",
            "--views",
            "0",
            "--size",
            "64x48",
            "--set-samples",
            "2",
            "--rays-per-beam",
            "256",
            "--repeats",
            "1",
            "--max-pvs-pixel-error=-1",
            "--pvs",
        ])
        .arg(&db)
        .arg(&m)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("pvs_pixel_error"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A stale database (another scene's) is refused by name.
    let out = mirrorvis().args(["table1", "--pvs"]).arg(&db).arg(common::manifest("mirror-45")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("two.pvs"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `demo`, `sweep` and `snapshot` through the binary on the small two-mirrors scene: each exits
/// 0 and writes what its documentation promises; a snapshot without a reference fails until
/// `--update` writes it, and then passes.
#[test]
fn demo_sweep_and_snapshot_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let m = common::manifest("two-mirrors");
    let ok = |out: std::process::Output| {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        out
    };
    let demo = dir.path().join("demo");
    ok(mirrorvis()
        .args(["demo", "--preset", "fast", "--source", "ray", "--size", "64x48", "--table-size", "64x48", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(&demo)
        .output()
        .unwrap());
    for file in ["report.md", "report.json", "table1.md", "table1.json"] {
        assert!(demo.join(file).is_file(), "demo wrote no {file}");
    }
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(demo.join("report.json")).unwrap()).unwrap();
    assert!(report.to_string().contains("down-the-corridor"), "every named view is in the report");

    let plots = dir.path().join("plots");
    let sweep_json = dir.path().join("sweep.json");
    ok(mirrorvis()
        .args(["sweep", "--source", "ray", "--views", "1", "--size", "64x48"])
        .args(["--densities", "a:samples=4,px=4;b:samples=4,px=4,cluster=16", "--json"])
        .arg(&sweep_json)
        .arg("--plot")
        .arg(&plots)
        .arg(&m)
        .output()
        .unwrap());
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&sweep_json).unwrap()).unwrap();
    let rows = rows.as_array().or_else(|| rows["rows"].as_array()).expect("sweep rows");
    assert_eq!(rows.len(), 2);
    for f in ["sweep.md", "time-vs-error.svg", "speedup-vs-error.svg"] {
        assert!(plots.join(f).is_file(), "sweep --plot wrote no {f}");
    }

    // A snapshot spec of our own beside a copy of the scene: one traced case, no reference yet.
    let scene_dir = dir.path().join("scene");
    std::fs::create_dir(&scene_dir).unwrap();
    std::fs::copy(&m, scene_dir.join("scene.toml")).unwrap();
    std::fs::write(
        scene_dir.join("snapshots.toml"),
        "bake_preset = \"fast\"\n[[cases]]\nview = \"oblique\"\nmode = \"trace\"\nsize = [32, 24]\ndepth = 2\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n",
    )
    .unwrap();
    let snapshot = |update: bool| {
        let mut c = mirrorvis();
        c.arg("snapshot").arg(scene_dir.join("scene.toml")).arg("--failures").arg(dir.path().join("failures"));
        if update {
            c.arg("--update");
        }
        c.env_remove("MIRRORVIS_UPDATE_SNAPSHOTS").output().unwrap()
    };
    let missing = snapshot(false);
    assert_eq!(
        missing.status.code(),
        Some(1),
        "a missing reference fails: {}",
        String::from_utf8_lossy(&missing.stderr)
    );
    ok(snapshot(true));
    assert!(scene_dir.join("snapshots").is_dir(), "--update wrote the references");
    ok(snapshot(false));
}
