use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};
use crate::scene::{export::export_obj, load_scene, summary::summarize};

#[derive(Args, Debug)]
pub struct SceneArgs {
    /// The scene manifest (scenes/<name>/scene.toml).
    pub manifest: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the geometry as OBJ + MTL, faces in polygon-id order.
    #[arg(long, value_name = "FILE")]
    pub export_obj: Option<PathBuf>,
}

pub fn run(a: SceneArgs) -> Result<()> {
    let scene = load_scene(&a.manifest)?;
    let summary = summarize(&scene);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary).map_err(|e| Error::Usage(e.to_string()))?);
    } else {
        println!("{summary}");
    }
    if let Some(p) = a.export_obj {
        export_obj(&scene, &p)?;
        eprintln!("wrote {} and its .mtl", p.display());
    }
    Ok(())
}
