//! The crate's error type: every failure names what it was reading (file, field, polygon).

use std::path::PathBuf;

/// Everything that can go wrong in mirrorvis, with enough context to fix the input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Manifest { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Obj { path: PathBuf, message: String },
    /// A semantic problem with a scene (mirror not planar, NaN coordinate, ...).
    #[error("scene '{scene}': {message}")]
    Scene { scene: String, message: String },
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Cache { path: PathBuf, message: String },
    /// A command-line value the CLI itself could not parse (only `cli` raises it).
    #[error("{0}")]
    Usage(String),
    /// A parameter outside what the code supports or means; `field` is its library name
    /// (`depth`, `face_res`); the CLI prints it as the flag that sets it.
    #[error("{field}: {message}")]
    Param { field: &'static str, message: String },
    /// A camera that cannot render (the message names the camera field).
    #[error("camera: {0}")]
    Camera(String),
    #[error("GPU: {0}")]
    Gpu(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub fn scene(scene: &str, message: impl Into<String>) -> Self {
        Error::Scene { scene: scene.to_string(), message: message.into() }
    }
}
