//! A PVS database decoded: never panic, never hang. The body is `mirrorvis::fuzzing::database_decode`, which
//! tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::database_decode(data));
