//! The snapshot API on the project's own frames (scenes/paper-hall/snapshots.toml): every case
//! matches its stored reference within its declared tolerance, the structured summary is an
//! insta snapshot, a missing reference fails without being written, and a changed frame fails
//! with the actual and difference images left for inspection.

mod common;

use mirrorvis::verify::snapshot::{run_snapshots, SnapshotMode, SnapshotOptions, SnapshotSpec};
use serde::Serialize;

#[derive(Serialize)]
struct CaseSummary {
    case: String,
    passed: bool,
    layers: usize,
    within_tolerance: bool,
}

#[test]
fn paper_hall_frames_match_their_references() {
    let manifest = common::manifest("paper-hall");
    let spec_path = manifest.with_file_name("snapshots.toml");
    let spec = SnapshotSpec::read(&spec_path).unwrap();
    let failures = tempfile::tempdir().unwrap();
    // References are read, never written, here (a missing one fails).
    let o = SnapshotOptions {
        reference_dir: spec_path.with_file_name("snapshots"),
        failure_dir: failures.path().to_path_buf(),
        update: false,
    };
    let world = common::world("paper-hall");
    let report = run_snapshots(&world, &spec, &o).unwrap();
    for r in &report.results {
        assert!(r.passed, "{}: {}", r.case, r.outcome);
    }
    let summary: Vec<CaseSummary> = report
        .results
        .iter()
        .map(|r| CaseSummary {
            case: r.case.clone(),
            passed: r.passed,
            layers: r.comparison.as_ref().map_or(0, |c| c.layers.len()),
            within_tolerance: r.outcome == "compared",
        })
        .collect();
    insta::assert_json_snapshot!("paper_hall_snapshot_cases", summary);
}

#[test]
fn a_missing_reference_fails_and_is_not_written_and_a_changed_frame_leaves_its_difference() {
    let world = common::world("two-mirrors");
    let view = world.scene.views.keys().next().unwrap().clone();
    let spec: SnapshotSpec = toml::from_str(&format!("[[cases]]\nview = \"{view}\"\nmode = \"trace\"\nsize = [48, 32]\ndepth = 2\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n")).unwrap();
    assert_eq!(spec.cases[0].mode, SnapshotMode::Trace);
    let refs = tempfile::tempdir().unwrap();
    let failures = tempfile::tempdir().unwrap();
    let mut o = SnapshotOptions {
        reference_dir: refs.path().to_path_buf(),
        failure_dir: failures.path().to_path_buf(),
        update: false,
    };
    let r = run_snapshots(&world, &spec, &o).unwrap();
    assert!(!r.passed());
    assert!(r.results[0].outcome.contains("no reference"), "{}", r.results[0].outcome);
    assert!(std::fs::read_dir(refs.path()).unwrap().next().is_none(), "nothing written without update");
    // Asked to update: written, then compared equal.
    o.update = true;
    assert!(run_snapshots(&world, &spec, &o).unwrap().passed());
    o.update = false;
    assert!(run_snapshots(&world, &spec, &o).unwrap().passed());
    // A reference from another view: fails, with the actual frame and difference images.
    let case = spec.cases[0].name();
    let other = world.scene.views.keys().nth(1).unwrap().clone();
    let other_spec: SnapshotSpec = toml::from_str(&format!("[[cases]]\nview = \"{other}\"\nmode = \"trace\"\nsize = [48, 32]\ndepth = 2\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n")).unwrap();
    let other_dir = tempfile::tempdir().unwrap();
    run_snapshots(
        &world,
        &other_spec,
        &SnapshotOptions {
            reference_dir: other_dir.path().to_path_buf(),
            failure_dir: failures.path().to_path_buf(),
            update: true,
        },
    )
    .unwrap();
    let src = other_dir.path().join(other_spec.cases[0].name());
    for f in ["color.exr", "ids.exr", "color.png"] {
        std::fs::copy(src.join(f), refs.path().join(&case).join(f)).unwrap();
    }
    let r = run_snapshots(&world, &spec, &o).unwrap();
    assert!(!r.passed(), "a different view must not match");
    for f in ["color.png", "ids.exr", "difference.png", "ids-difference-layer0.png"] {
        assert!(failures.path().join(&case).join(f).is_file(), "{f}");
    }
}
