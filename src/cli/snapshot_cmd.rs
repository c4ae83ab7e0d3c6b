use std::path::PathBuf;

use crate::cli::io::outln;
use clap::Args;

use crate::error::{Error, Result};
use crate::output::guard::{check_outputs, scene_inputs, Output};
use crate::output::write_json_report;
use crate::verify::snapshot::{run_snapshots, SnapshotOptions, SnapshotSpec, UPDATE_ENV};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct SnapshotArgs {
    pub manifest: PathBuf,
    /// The snapshot spec (default: snapshots.toml beside the manifest).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Write missing or failing references (also: MIRRORVIS_UPDATE_SNAPSHOTS=1).
    #[arg(long)]
    pub update: bool,
    /// Where actual frames and difference images of failed cases go (one folder per case; not
    /// inside `demo`'s `mirrorvis-out`, which is replaced as a whole).
    #[arg(long, default_value = "mirrorvis-snapshot-failures")]
    pub failures: PathBuf,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: SnapshotArgs) -> Result<()> {
    let spec_path = a
        .spec
        .clone()
        .unwrap_or_else(|| a.manifest.parent().unwrap_or(std::path::Path::new(".")).join("snapshots.toml"));
    let mut inputs = scene_inputs(&a.manifest);
    inputs.push(spec_path.clone());
    // The references are inputs (a folder of them): neither `--failures` nor `--json` may
    // write among them, with or without `--update` (which rewrites them itself, case by case).
    let mut o = SnapshotOptions::beside(&spec_path, a.failures.clone());
    inputs.push(o.reference_dir.clone());
    let mut outputs: Vec<Output> = a.json.iter().map(|j| Output::report("json", j)).collect();
    outputs.push(Output::folder("failures", &a.failures));
    check_outputs(&inputs, &outputs)?;
    let spec = SnapshotSpec::read(&spec_path)?;
    let world = World::load(&a.manifest, &PrepareOptions::default())?;
    o.update |= a.update;
    let report = run_snapshots(&world, &spec, &o)?;
    for r in &report.results {
        outln!("{} {}: {}", if r.passed { "ok  " } else { "FAIL" }, r.case, r.outcome);
    }
    if let Some(j) = &a.json {
        write_json_report(j, &report)?;
    }
    let failed = report.results.iter().filter(|r| !r.passed).count();
    if failed > 0 {
        return Err(Error::Usage(format!(
            "{failed} of {} snapshots failed for {} (to accept the new frames: {UPDATE_ENV}=1 or --update)",
            report.results.len(),
            spec_path.display()
        )));
    }
    Ok(())
}
