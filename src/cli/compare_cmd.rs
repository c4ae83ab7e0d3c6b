use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::cli::io::out;
use crate::compare::tolerance::Tolerances;
use crate::compare::{compare_and_classify, compare_frames, write_difference_images};
use crate::error::{Error, Result};
use crate::geometry::Camera;
use crate::output::write::FolderUnit;
use crate::output::{read_frame, write_json_report};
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

/// The files `--diff` writes (its folder is replaced as a unit).
const DIFF_FILES: &[&str] = &["difference.png", "ids-difference-layer*"];

/// The camera recorded in a frame folder's stats.json (the `camera` of the
/// [`crate::output::FrameHeader`] that trace and render write at the top level).
fn recorded_camera(dir: &Path, frame: (u32, u32)) -> Result<Camera> {
    let p = dir.join("stats.json");
    crate::output::parse_recorded_camera(&crate::util::read_input_text(&p)?, &p, frame)
}

pub fn run(a: CompareArgs) -> Result<()> {
    crate::output::guard::check_compare(
        &a.reference,
        &a.test,
        a.scene.as_deref(),
        a.json.as_deref(),
        a.diff.as_deref(),
    )?;
    if let Some(m) = a.max_real_rate {
        if !(m.is_finite() && (0.0..=1.0).contains(&m)) {
            return Err(Error::Usage(format!("--max-real-rate {m}: a share of the frame, a finite number in [0, 1]")));
        }
    }
    if let Some(d) = a.depth {
        if d > crate::tracer::frame::MAX_TRACE_DEPTH {
            return Err(Error::Usage(format!(
                "--depth {d}: at most {} bounces",
                crate::tracer::frame::MAX_TRACE_DEPTH
            )));
        }
    }
    let diff = a.diff.as_deref().map(|d| FolderUnit::begin("diff", d, DIFF_FILES)).transpose()?;
    let r = read_frame(&a.reference)?;
    let t = read_frame(&a.test)?;
    let c = match &a.scene {
        Some(manifest) => {
            let world = World::load(manifest, &PrepareOptions::default())?;
            let camera = recorded_camera(&a.reference, (r.width, r.height))?;
            let depth = a.depth.unwrap_or(r.ids.len().max(t.ids.len()) as u32 - 1);
            crate::tracer::frame::check_trace(&camera, depth)?;
            compare_and_classify(&world, &camera, depth, &r, &t, None, &Tolerances::classify_beside(manifest)?)?
        }
        None if a.max_real_rate.is_some() => return Err(Error::Usage("--max-real-rate needs --scene".into())),
        None => compare_frames(&r, &t)?,
    };
    let mut text = format!(
        "{}x{}  FLIP mean {:.4}  p95 {:.4}  p99 {:.4}  PSNR {:.2} dB\n",
        c.width, c.height, c.flip_mean, c.flip_p95, c.flip_p99, c.psnr_db
    );
    text += "layer  mismatch      3x3-explained  unexplained  unexplained rate\n";
    for l in &c.layers {
        let _ = writeln!(
            text,
            "{:>5}  {:>8} ({:.2e})  {:>13}  {:>11}  {:.2e}",
            l.layer, l.mismatched, l.mismatch_rate, l.explained, l.unexplained, l.unexplained_rate
        );
    }
    if let Some(cl) = &c.classes {
        text += "layer  tie  edge  pvs  real  real rate\n";
        for l in &cl.layers {
            let k = &l.counts;
            let _ = writeln!(
                text,
                "{:>5}  {:>3}  {:>4}  {:>3}  {:>4}  {:.2e}",
                l.layer, k.tie, k.edge, k.pvs, k.real, l.real_rate
            );
        }
        for g in &cl.worst_real {
            let _ = writeln!(
                text,
                "real: layer {} expected {} got {}: {} px, first at ({}, {})",
                g.layer, g.reference, g.test, g.pixels, g.at.0, g.at.1
            );
        }
    }
    out(&text)?;
    if let Some(p) = &a.json {
        write_json_report(p, &c)?;
    }
    if let Some(unit) = diff {
        write_difference_images(&r, &t, c.classes.as_ref(), unit.path())?;
        unit.commit()?;
    }
    match (a.max_real_rate, c.max_real_rate()) {
        (Some(max), Some(real)) if real > max => {
            Err(Error::Usage(format!("compare failed: real mismatch rate {real:.3e} > {max:.3e}")))
        }
        _ => Ok(()),
    }
}
