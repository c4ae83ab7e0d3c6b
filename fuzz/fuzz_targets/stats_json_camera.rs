//! A frame folder's stats.json camera, parsed and validated: never panic; an accepted camera has a finite basis. The body is `mirrorvis::fuzzing::stats_json_camera`, which tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::stats_json_camera(data));
