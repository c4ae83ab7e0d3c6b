//! An OBJ file (with a fixed MTL) loaded as a scene: never panic, never hang.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("mirrorvis-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let obj = dir.join("m.obj");
    if std::fs::write(&obj, data).is_ok() {
        let _ = mirrorvis::scene::obj::load_obj(&obj);
    }
});
