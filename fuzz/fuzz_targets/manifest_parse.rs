//! A manifest, parsed and built against a built-in generator: never panic, never hang.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new("fuzz.toml");
        if let Ok(m) = mirrorvis::scene::manifest::Manifest::from_str(text, path) {
            // Only generated geometry: no file system access from fuzz input.
            if m.geometry.obj.is_none() && m.geometry.generator.as_deref() != Some("paper-hall") {
                let _ = mirrorvis::scene::build_scene(&m, std::path::Path::new("/nonexistent"), None);
            }
        }
    }
});
