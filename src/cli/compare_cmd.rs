use std::path::{Path, PathBuf};

use clap::Args;

use crate::compare::tolerance::Tolerances;
use crate::compare::{compare_and_classify, compare_frames, write_difference_images};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::output::{read_frame, write_json};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The reference frame folder (e.g. a `trace` output).
    pub reference: PathBuf,
    /// The tested frame folder (e.g. a `render` output).
    pub test: PathBuf,
    /// The scene both frames show: classifies every mismatch with the tracer (tie / edge /
    /// real), with the camera from the reference's stats.json and the tolerances beside it.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Bounce depth of the frames (default: their number of ID layers − 1).
    #[arg(long)]
    pub depth: Option<u32>,
    /// Fail (exit 1) when any layer's `real` share exceeds this (needs --scene).
    #[arg(long)]
    pub max_real_rate: Option<f64>,
    /// Write the comparison as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write difference.png and per-layer ID difference images into this folder.
    #[arg(long)]
    pub diff: Option<PathBuf>,
}

/// The camera recorded in a frame folder's stats.json (the `camera` of the
/// [`crate::output::FrameHeader`] that trace and render write at the top level).
fn recorded_camera(dir: &Path) -> Result<Camera> {
    let p = dir.join("stats.json");
    let text = crate::util::read_input_text(&p)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::Usage(format!("{}: {e}", p.display())))?;
    serde_json::from_value(v["camera"].clone())
        .map_err(|e| Error::Usage(format!("{}: no usable `camera` ({e})", p.display())))
}

pub fn run(a: CompareArgs) -> Result<()> {
    crate::output::guard::check_compare(&a.reference, &a.test, a.json.as_deref(), a.diff.as_deref())?;
    let r = read_frame(&a.reference)?;
    let t = read_frame(&a.test)?;
    let c = match &a.scene {
        Some(manifest) => {
            let world = World::load(manifest, &PrepareOptions::default())?;
            let camera = recorded_camera(&a.reference)?;
            let depth = a.depth.unwrap_or(r.ids.len().max(t.ids.len()) as u32 - 1);
            compare_and_classify(&world, &camera, depth, &r, &t, None, &Tolerances::classify_beside(manifest)?)?
        }
        None if a.max_real_rate.is_some() => return Err(Error::Usage("--max-real-rate needs --scene".into())),
        None => compare_frames(&r, &t)?,
    };
    println!(
        "{}x{}  FLIP mean {:.4}  p95 {:.4}  p99 {:.4}  PSNR {:.2} dB",
        c.width, c.height, c.flip_mean, c.flip_p95, c.flip_p99, c.psnr_db
    );
    println!("layer  mismatch      3x3-explained  unexplained  unexplained rate");
    for l in &c.layers {
        println!(
            "{:>5}  {:>8} ({:.2e})  {:>13}  {:>11}  {:.2e}",
            l.layer, l.mismatched, l.mismatch_rate, l.explained, l.unexplained, l.unexplained_rate
        );
    }
    if let Some(cl) = &c.classes {
        println!("layer  tie  edge  pvs  real  real rate");
        for l in &cl.layers {
            let k = &l.counts;
            println!("{:>5}  {:>3}  {:>4}  {:>3}  {:>4}  {:.2e}", l.layer, k.tie, k.edge, k.pvs, k.real, l.real_rate);
        }
        for g in &cl.worst_real {
            println!(
                "real: layer {} expected {} got {}: {} px, first at ({}, {})",
                g.layer, g.reference, g.test, g.pixels, g.at.0, g.at.1
            );
        }
    }
    if let Some(p) = &a.json {
        write_json(p, &c)?;
    }
    if let Some(d) = &a.diff {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
        write_difference_images(&r, &t, c.classes.as_ref(), d)?;
    }
    match (a.max_real_rate, c.max_real_rate()) {
        (Some(max), Some(real)) if real > max => {
            Err(Error::Usage(format!("compare failed: real mismatch rate {real:.3e} > {max:.3e}")))
        }
        _ => Ok(()),
    }
}
