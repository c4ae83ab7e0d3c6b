use std::path::PathBuf;

use clap::Args;

use crate::compare::{compare_frames, write_difference_images};
use crate::error::{Error, Result};
use crate::output::{read_frame, write_json};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The reference frame folder (e.g. a `trace` output).
    pub reference: PathBuf,
    /// The tested frame folder (e.g. a `render` output).
    pub test: PathBuf,
    /// Write the comparison as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write difference.png and per-layer ID difference images into this folder.
    #[arg(long)]
    pub diff: Option<PathBuf>,
}

pub fn run(a: CompareArgs) -> Result<()> {
    let r = read_frame(&a.reference)?;
    let t = read_frame(&a.test)?;
    let c = compare_frames(&r, &t)?;
    println!(
        "{}x{}  FLIP mean {:.4}  p95 {:.4}  p99 {:.4}  PSNR {:.2} dB",
        c.width, c.height, c.flip_mean, c.flip_p95, c.flip_p99, c.psnr_db
    );
    println!("layer  mismatch      explained  unexplained  unexplained rate");
    for l in &c.layers {
        println!(
            "{:>5}  {:>8} ({:.2e})  {:>9}  {:>11}  {:.2e}",
            l.layer, l.mismatched, l.mismatch_rate, l.explained, l.unexplained, l.unexplained_rate
        );
    }
    if let Some(p) = &a.json {
        write_json(p, &c)?;
    }
    if let Some(d) = &a.diff {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
        write_difference_images(&r, &t, d)?;
    }
    Ok(())
}
