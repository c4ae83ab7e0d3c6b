//! Camera selection shared by `trace`, `render` and friends: a named view or an explicit one.

use clap::Args;

use crate::cli::parse::{parse_size, parse_vec3};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::scene::Scene;

#[derive(Args, Debug, Clone)]
pub struct CameraArgs {
    /// A named view from the manifest.
    #[arg(long, conflicts_with_all = ["eye", "target"])]
    pub view: Option<String>,
    /// Eye position x,y,z (with --target).
    #[arg(long, requires = "target", allow_hyphen_values = true)]
    pub eye: Option<String>,
    /// Look-at point x,y,z.
    #[arg(long, requires = "eye", allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Up vector x,y,z.
    #[arg(long, default_value = "0,1,0", allow_hyphen_values = true)]
    pub up: String,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 60.0)]
    pub vfov: f32,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", allow_hyphen_values = true)]
    pub size: String,
}

impl CameraArgs {
    /// The camera, and the view's name (or "custom").
    pub fn camera(&self, scene: &Scene) -> Result<(Camera, String)> {
        let (width, height) = parse_size(&self.size)?;
        let (eye, target, up, vfov, name) = match (&self.view, &self.eye, &self.target) {
            (Some(v), _, _) => {
                let spec = scene.views.get(v).ok_or_else(|| {
                    let known: Vec<&str> = scene.views.keys().map(String::as_str).collect();
                    Error::Usage(format!(
                        "scene '{}' has no view named '{v}' (views: {})",
                        scene.name,
                        if known.is_empty() { "none".into() } else { known.join(", ") }
                    ))
                })?;
                (spec.eye, spec.target, spec.up, spec.vfov_deg, v.clone())
            }
            (None, Some(e), Some(t)) => (
                parse_vec3("--eye", e)?,
                parse_vec3("--target", t)?,
                parse_vec3("--up", &self.up)?,
                self.vfov,
                "custom".to_string(),
            ),
            _ => return Err(Error::Usage("give --view NAME, or --eye x,y,z and --target x,y,z".into())),
        };
        let camera = Camera { eye, target, up, vfov_deg: vfov, width, height, near: scene.near };
        camera.validate().map_err(Error::Usage)?;
        // Float precision (docs/CONVENTIONS.md): an eye as far out as f32 resolves the scene.
        let extent = scene.bounds.diagonal();
        crate::scene::load::check_point_precision(extent, eye.abs().max(target.abs()).max_element())
            .map_err(|e| Error::Usage(format!("--eye/--target: {e}")))?;
        Ok((camera, name))
    }
}
