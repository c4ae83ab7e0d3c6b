//! A manifest, parsed and built against a built-in generator: never panic, never hang. The body is `mirrorvis::fuzzing::manifest_parse`, which
//! tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::manifest_parse(data));
