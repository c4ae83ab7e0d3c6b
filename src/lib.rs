//! mirrorvis: a real-time walkthrough renderer with global planar-mirror reflections
//! (Hua & Peng 2000) and the ray tracer that measures it. See ARCHITECTURE.md.

pub mod bake;
pub mod budget;
pub mod bvh;
pub mod cli;
pub mod compare;
pub mod diffuse;
pub mod error;
pub mod fuzzing;
pub mod geometry;
pub mod gpu;
pub mod ids;
pub mod output;
pub mod pvs;
pub mod scene;
pub mod tracer;
pub mod util;
pub mod verify;
pub mod walk;
pub mod world;

pub use error::{Error, Result};
pub use world::{PrepareOptions, World};
