//! Hostile input, one case per class (issue 14): every case runs the real `mirrorvis` binary
//! and must exit non-zero without a panic, abort or hang, name the flag, field or file at
//! fault, and leave every input byte-identical. The tables are in `tests/bad_input/`.

#[path = "bad_input/cli_cases.rs"]
mod cli_cases;
#[path = "bad_input/file_cases.rs"]
mod file_cases;
#[path = "bad_input/harness.rs"]
mod harness;
#[path = "bad_input/manifest_cases.rs"]
mod manifest_cases;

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
