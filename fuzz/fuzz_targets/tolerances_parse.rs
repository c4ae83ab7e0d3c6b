//! A scene's tolerances.toml, parsed and validated: never panic; what validation accepts is finite. The body is `mirrorvis::fuzzing::tolerances_parse`, which tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::tolerances_parse(data));
