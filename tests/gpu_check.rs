//! benches/gpu-check.sh, the one-command GPU speed check, run in its reduced form on whatever
//! adapter this machine has (lavapipe in CI): it must finish and write one JSON that names the
//! adapter and holds both bakes and Table 1 at both sizes.

use std::process::Command;

#[test]
fn gpu_check_reduced_writes_one_json_with_every_figure() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("bash")
        .arg(format!("{root}/benches/gpu-check.sh"))
        .args(["--reduced", "--out"])
        .arg(dir.path())
        .env("MIRRORVIS", env!("CARGO_BIN_EXE_mirrorvis"))
        .output()
        .expect("bash runs");
    assert!(out.status.success(), "gpu-check failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.path().join("gpu-check.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}:\n{text}"));
    assert!(!json["adapter"].as_str().unwrap().is_empty(), "{text}");
    assert_eq!(json["reduced"], true);
    assert_eq!(json["bake"]["ray"]["source"], "ray");
    assert_eq!(json["bake"]["gpu"]["source"], "gpu");
    let sizes: Vec<(u64, u64)> = json["table1"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t["width"].as_u64().unwrap(), t["height"].as_u64().unwrap()))
        .collect();
    assert_eq!(sizes, vec![(320, 240), (640, 360)]);
    for t in json["table1"].as_array().unwrap() {
        assert_eq!(t["adapter"], json["adapter"]);
        assert!(!t["rows"].as_array().unwrap().is_empty());
    }
}
