//! The `mirrorvis` command line. Each subcommand is a thin layer over the library; errors are
//! printed with their context and give a non-zero exit code, never a panic.

mod bake_cmd;
mod camera_args;
mod compare_cmd;
mod demo_cmd;
pub mod io;
pub mod parse;
mod render_cmd;
mod scene_cmd;
mod snapshot_cmd;
mod sweep_cmd;
mod table1_cmd;
mod trace_cmd;
mod verify_cmd;
mod walk_cmd;

use crate::cli::io::say;
use clap::{Parser, Subcommand};

pub use camera_args::CameraArgs;

#[derive(Parser, Debug)]
#[command(
    name = "mirrorvis",
    version,
    about = "Walkthrough rendering with planar mirrors (Hua & Peng 2000), verified against a ray tracer"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The main job: bake paper-hall (cached), overlay frames against the ray tracer, Table 1,
    /// and a report in ./mirrorvis-out/.
    Demo(demo_cmd::DemoArgs),
    /// Summarise a scene; optionally export it as OBJ in polygon-id order.
    Scene(scene_cmd::SceneArgs),
    /// Ray-trace a ground-truth frame (colour EXR + PNG, ID layers EXR, stats.json).
    Trace(trace_cmd::TraceArgs),
    /// Rasterise a frame on the GPU (wgpu): brute-force or frustum-culled planar mirrors.
    Render(render_cmd::RenderArgs),
    /// Compare two frame folders: ID mismatches per layer, FLIP, PSNR, difference images.
    Compare(compare_cmd::CompareArgs),
    /// Bake the PVS database (map F with incident beams, map G) with GPU ID buffers or rays.
    Bake(bake_cmd::BakeArgs),
    /// Print a PVS database's parameters and per-cell statistics.
    Inspect(bake_cmd::InspectArgs),
    /// Render a camera path (overlay, frustum or brute): frames, per-frame CSV/JSON, contact sheet.
    Walk(walk_cmd::WalkArgs),
    /// The paper's Table 1 for the scene's named views: overlay, frustum and brute side by side.
    Table1(table1_cmd::Table1Args),
    /// Error decomposition, PVS set miss rates by ray sampling, speed-ups; thresholds fail CI.
    Verify(verify_cmd::VerifyArgs),
    /// Render the scene's snapshot cases and compare them with the stored references.
    Snapshot(snapshot_cmd::SnapshotArgs),
    /// Bake and verify a series of densities; time and speed-up against error, Pareto fronts.
    Sweep(sweep_cmd::SweepArgs),
}

/// Runs the CLI and returns the process exit code.
pub fn main() -> i32 {
    init_logging();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap's own output (--help, usage errors) to a closed or full stream: no panic.
            let printed = e.print();
            return match printed {
                _ if e.use_stderr() => 2,
                Ok(()) => 0,
                Err(p) if p.kind() == std::io::ErrorKind::BrokenPipe => io::BROKEN_PIPE_EXIT,
                Err(_) => 1,
            };
        }
    };
    let result = match cli.command {
        Command::Demo(a) => demo_cmd::run(a),
        Command::Scene(a) => scene_cmd::run(a),
        Command::Trace(a) => trace_cmd::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::Compare(a) => compare_cmd::run(a),
        Command::Bake(a) => bake_cmd::run(a),
        Command::Inspect(a) => bake_cmd::inspect(a),
        Command::Walk(a) => walk_cmd::run(a),
        Command::Table1(a) => table1_cmd::run(a),
        Command::Verify(a) => verify_cmd::run(a),
        Command::Snapshot(a) => snapshot_cmd::run(a),
        Command::Sweep(a) => sweep_cmd::run(a),
    };
    match result {
        Ok(()) => 0,
        // A closed stdout (`| head`): the reader wanted no more; quiet, as Unix tools are.
        Err(e) if io::is_broken_pipe(&e) => io::BROKEN_PIPE_EXIT,
        Err(e) => {
            say!("error: {}", cli_message(&e));
            1
        }
    }
}

/// An error as the command line says it: a library parameter is named by the flag that sets
/// it (`face_res` → `--face-res`).
pub fn cli_message(e: &crate::Error) -> String {
    /// The flag that sets a library field: its name with dashes, but where the flag is shorter.
    fn flag_of(field: &str) -> String {
        match field {
            "cluster_polygons" => "cluster".to_string(),
            "refine_rays" => "refine".to_string(),
            "global_sampling" => "global".to_string(),
            other => other.replace('_', "-"),
        }
    }
    match e {
        crate::Error::Param { field, message } => format!("--{} {message}", flag_of(field)),
        other => other.to_string(),
    }
}

/// A logger, so that wgpu's and our `log::warn!`/`error!` reports are never silent.
pub fn init_logging() {
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"))
        .format_timestamp(None)
        .try_init();
}
