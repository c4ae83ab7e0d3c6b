//! A PVS database decoded: never panic, never hang (errors are fine).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mirrorvis::bake::PvsDatabase::decode(data, std::path::Path::new("fuzz.pvs"));
});
