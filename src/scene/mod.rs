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
pub use model::*;
