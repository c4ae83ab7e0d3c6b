//! A PVS database built from the input with valid checksums and random contents, decoded and
//! validated against a scene: never panic, no false refusal. The body is
//! `mirrorvis::fuzzing::database_structured`, which tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::database_structured(data));
