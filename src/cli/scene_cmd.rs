use std::path::PathBuf;

use crate::cli::io::{outln, say};
use clap::Args;

use crate::error::{Error, Result};
use crate::output::guard::{check_outputs, scene_inputs, Output};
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
    /// Check the geometry (coplanar overlaps, zero-area and non-planar polygons, geometry on a
    /// mirror's plane, winding, vertices) and suggest manifest fixes; exit 1 on problems.
    #[arg(long)]
    pub lint: bool,
}

/// Findings printed per kind before "… and N more" (the JSON has them all).
const SHOWN: usize = 8;

fn lint(scene: &crate::scene::Scene, json: bool) -> Result<()> {
    let r = crate::scene::lint::lint(scene);
    if json {
        outln!("{}", serde_json::to_string_pretty(&r).map_err(|e| Error::Usage(e.to_string()))?);
    } else {
        outln!(
            "lint {}: {} polygons, {} findings, {} problems ({:.2} s)",
            r.scene,
            r.polygons,
            r.findings.len(),
            r.problems,
            r.seconds
        );
        for kind in <crate::scene::lint::LintKind as crate::util::Named>::ALL {
            let of: Vec<_> = r.findings.iter().filter(|f| f.kind == *kind).collect();
            for f in of.iter().take(SHOWN) {
                outln!("  {kind}: {}", f.detail);
            }
            if of.len() > SHOWN {
                outln!("  {kind}: ... and {} more", of.len() - SHOWN);
            }
        }
        for s in &r.suggestions {
            outln!("suggested fix: {s}");
        }
    }
    if r.problems > 0 {
        return Err(Error::Usage(format!("scene lint of {}: {} problems", scene.name, r.problems)));
    }
    Ok(())
}

pub fn run(a: SceneArgs) -> Result<()> {
    if let Some(p) = &a.export_obj {
        let outputs = [Output::file("export_obj", p), Output::file("export_obj", p.with_extension("mtl"))];
        check_outputs(&scene_inputs(&a.manifest), &outputs)?;
    }
    let scene = load_scene(&a.manifest)?;
    if a.lint {
        return lint(&scene, a.json);
    }
    let summary = summarize(&scene);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&summary).map_err(|e| Error::Usage(e.to_string()))?);
    } else {
        outln!("{summary}");
    }
    if let Some(p) = a.export_obj {
        export_obj(&scene, &p)?;
        say!("wrote {} and its .mtl", p.display());
    }
    Ok(())
}
