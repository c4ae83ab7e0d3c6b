//! Scenes: the manifest, OBJ loading, generated scenes, mirror fitting, and export.

pub mod builder;
pub mod clusters;
pub mod export;
pub mod generate;
pub mod lint;
pub mod load;
pub mod manifest;
pub mod model;
pub mod obj;
pub mod summary;

pub use clusters::{ClusterTable, CLUSTER_TRIANGLES};
pub use load::{build_scene, load_scene};

/// `scenes/NAME/scene.toml` of this repository, loaded: the unit tests' scenes.
#[cfg(test)]
pub fn bundled(name: &str) -> Scene {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml");
    load_scene(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
pub use model::*;
