//! Hostile input, one case per class (issues 14 and 24): every case runs the real `mirrorvis`
//! binary and must exit non-zero without a panic, abort or hang, name the flag, field or file
//! at fault, and leave every input byte-identical — links, FIFOs and devices still what they
//! were, old outputs intact (a case that must succeed, such as a tampered cache entry that is
//! made again, says what must hold after it). The tables are in `tests/bad_input/`; the counts
//! by family print with `--nocapture`.

#[path = "bad_input/cli_cases.rs"]
mod cli_cases;
#[path = "bad_input/file_cases.rs"]
mod file_cases;
#[path = "bad_input/harness.rs"]
mod harness;
#[path = "bad_input/manifest_cases.rs"]
mod manifest_cases;
#[path = "bad_input/round2_cases.rs"]
mod round2_cases;

#[test]
fn cli_values() {
    harness::run_table("cli", cli_cases::cases(), 80);
}

#[test]
fn manifests() {
    harness::run_table("manifest", manifest_cases::cases(), 90);
}

#[test]
fn obj_files() {
    harness::run_table("obj", file_cases::obj_cases(), 15);
}

#[test]
fn databases() {
    harness::run_table("database", file_cases::database_cases(), 30);
}

#[test]
fn frame_folders() {
    harness::run_table("frames", file_cases::frame_cases(), 12);
}

#[test]
fn output_paths() {
    harness::run_table("outputs", file_cases::output_cases(), 20);
}

#[test]
fn special_files() {
    harness::run_table("special files", file_cases::special_file_cases(), 10);
}

#[test]
fn writes() {
    harness::run_table("writes", round2_cases::write_cases(), 30);
}

#[test]
fn folder_units() {
    harness::run_table("folder units", round2_cases::folder_cases(), 11);
}

#[test]
fn names() {
    harness::run_table("names", round2_cases::name_cases(), 18);
}

#[test]
fn special_reads() {
    harness::run_table("special reads", round2_cases::special_read_cases(), 12);
}

#[test]
fn budgets() {
    harness::run_table("budgets", round2_cases::budget_cases(), 14);
}

#[test]
fn closed_output() {
    harness::run_table("closed output", round2_cases::closed_output_cases(), 12);
}

#[test]
fn caches() {
    harness::run_table("caches", round2_cases::cache_cases(), 4);
}

#[test]
fn values() {
    harness::run_table("values", round2_cases::value_cases(), 30);
}

#[test]
fn precision() {
    harness::run_table("precision", round2_cases::precision_cases(), 9);
}

/// A full stderr (the error message cannot be written): exit 1, not a panic or a signal.
#[test]
fn full_stderr_is_no_panic() {
    let d = tempfile::tempdir().unwrap();
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_mirrorvis"))
        .args(["scene", &d.path().join("nope.toml").to_string_lossy()])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap())
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(1), "{status}");
}

/// A frame folder is one unit: `trace` killed at any moment leaves the old folder whole (all
/// four files byte-identical) or the new one whole, never a mix; and no temporary is left in it.
#[test]
fn a_killed_trace_leaves_the_old_folder_or_the_new_one() {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("scene.toml");
    std::fs::write(&m, harness::scene_text("mirror-45")).unwrap();
    let out = d.path().join("o");
    let trace = |size: &str| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_mirrorvis"));
        c.args(["trace", "--view", "front", "--depth", "1", "--size", size, "--out"])
            .arg(&out)
            .arg(&m)
            .env("MIRRORVIS_CACHE_DIR", d.path().join(".cache"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        c
    };
    assert!(trace("32x24").status().unwrap().success());
    let files = ["color.exr", "color.png", "ids.exr", "stats.json"];
    let read = || files.map(|f| std::fs::read(out.join(f)).unwrap());
    let mut state = read();
    let mut state_size = (32u32, 24u32);
    let mut outcomes = (0, 0);
    // Runs of two sizes in turn, each killed a little later than the one before: after each,
    // the folder is the previous state byte for byte, or wholly the killed run's frame.
    for k in 0..40u64 {
        let (w, h) = if k % 2 == 0 { (640u32, 480u32) } else { (480, 360) };
        let mut child = trace(&format!("{w}x{h}")).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(5 * k));
        let _ = child.kill();
        let _ = child.wait();
        let now = read();
        if now == state {
            outcomes.0 += 1;
            continue;
        }
        let f = mirrorvis::output::read_frame(&out).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&now[3]).unwrap();
        assert_eq!((f.width, f.height, v["camera"]["width"].as_u64()), (w, h, Some(w as u64)), "a mixed folder");
        // The same frame size renders the same images (only the stats' timings differ).
        if state_size != (w, h) {
            assert!(now.iter().zip(&state).all(|(a, b)| a != b), "some files old, some new");
        }
        outcomes.1 += 1;
        state = now;
        state_size = (w, h);
    }
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| files.contains(&n.as_str())), "left in the folder: {names:?}");
    println!("killed traces: {} left the old folder, {} the new one", outcomes.0, outcomes.1);
}
