//! An OBJ file loaded as a scene: never panic, never hang. The body is `mirrorvis::fuzzing::obj_load`, which
//! tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::obj_load(data));
