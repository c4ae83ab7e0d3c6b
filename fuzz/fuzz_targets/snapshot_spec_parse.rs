//! A snapshots.toml, parsed and validated: never panic; every accepted case's name is a plain file name. The body is `mirrorvis::fuzzing::snapshot_spec_parse`, which tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::snapshot_spec_parse(data));
