//! The beam / patch index math (ids, beam codes, exit patches, the patch quadtree): never panic, never hang. The body is `mirrorvis::fuzzing::beam_patch_math`, which
//! tests/fuzz_smoke.rs also runs on stable.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mirrorvis::fuzzing::beam_patch_math(data));
