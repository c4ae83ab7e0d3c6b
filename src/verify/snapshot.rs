//! Snapshot testing for users' CI: render a declared set of views, compare them against stored
//! reference frames with declared tolerances (`real` mismatches as the tracer classifies them,
//! the 3 × 3-unexplained share, FLIP), write the actual
//! frame and difference images on failure, and never write a missing reference unless asked
//! (`MIRRORVIS_UPDATE_SNAPSHOTS=1` or `update = true`).
//!
//! The spec is `snapshots.toml` beside the scene; references live in `snapshots/<case>/` beside
//! it (`color.exr`, `color.png`, `ids.exr`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::bake::{bake_with, SourceChoice};
use crate::compare::tolerance::ClassifyTolerance;
use crate::compare::{compare_and_classify, write_difference_images, FrameComparison};
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, Renderer};
use crate::output::{read_frame, write_frame};
use crate::pvs::{BakeParams, Preset};
use crate::tracer::{trace_frame, Frame};
use crate::walk::{FrameMode, PvsRuntime, WalkRenderer};
use crate::world::World;

/// The environment variable that allows writing missing or changed references.
pub const UPDATE_ENV: &str = "MIRRORVIS_UPDATE_SNAPSHOTS";

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SnapshotMode {
    Trace,
    Brute,
    Frustum,
    /// From a bake made on the fly with `bake_preset` and the ray source (deterministic).
    Overlay,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotCase {
    pub view: String,
    pub mode: SnapshotMode,
    pub size: [u32; 2],
    pub depth: u32,
    /// Per ID layer, against the reference (the 3 × 3 rule).
    pub max_unexplained_id_mismatch: f64,
    /// Per ID layer, the share of the frame the tracer classifies `real` (default 0: a
    /// difference nothing explains fails).
    #[serde(default)]
    pub max_real_rate: f64,
    pub max_flip_mean: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotSpec {
    /// The bake preset for overlay cases.
    #[serde(default = "default_preset")]
    pub bake_preset: Preset,
    /// How mismatches are classified.
    #[serde(default)]
    pub classify: ClassifyTolerance,
    pub cases: Vec<SnapshotCase>,
}

fn default_preset() -> Preset {
    Preset::Fast
}

impl SnapshotCase {
    pub fn name(&self) -> String {
        format!("{}-{:?}-{}x{}-d{}", self.view, self.mode, self.size[0], self.size[1], self.depth).to_lowercase()
    }
}

impl SnapshotSpec {
    pub fn read(path: &Path) -> Result<SnapshotSpec> {
        let s: SnapshotSpec = crate::util::read_toml(path)?;
        if s.cases.is_empty() {
            return Err(Error::Manifest {
                path: path.to_path_buf(),
                message: "cases: the snapshot list is empty".into(),
            });
        }
        Ok(s)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct SnapshotResult {
    pub case: String,
    pub passed: bool,
    /// "compared", "written (update)", or why it failed.
    pub outcome: String,
    pub comparison: Option<FrameComparison>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SnapshotReport {
    pub scene: String,
    pub results: Vec<SnapshotResult>,
}

impl SnapshotReport {
    pub fn passed(&self) -> bool {
        self.results.iter().all(|r| r.passed)
    }
}

pub struct SnapshotOptions {
    /// Where reference frames live (`<scene dir>/snapshots`).
    pub reference_dir: PathBuf,
    /// Where actual frames and difference images of failed cases go.
    pub failure_dir: PathBuf,
    /// Write missing or failing references instead of failing.
    pub update: bool,
}

impl SnapshotOptions {
    /// Beside the scene's manifest; `update` from [`UPDATE_ENV`].
    pub fn beside(manifest: &Path, failure_dir: PathBuf) -> SnapshotOptions {
        let dir = manifest.parent().unwrap_or(Path::new(".")).join("snapshots");
        SnapshotOptions { reference_dir: dir, failure_dir, update: std::env::var(UPDATE_ENV).is_ok_and(|v| v == "1") }
    }
}

/// Renders every case and compares it with its reference.
pub fn run_snapshots(world: &World, spec: &SnapshotSpec, o: &SnapshotOptions) -> Result<SnapshotReport> {
    let scene = &world.scene;
    let needs_gpu = spec.cases.iter().any(|c| c.mode != SnapshotMode::Trace);
    let needs_pvs = spec.cases.iter().any(|c| c.mode == SnapshotMode::Overlay);
    let mut walk = if needs_gpu {
        let pvs = if needs_pvs {
            let p = BakeParams::for_scene(spec.bake_preset, scene);
            Some(PvsRuntime::new(scene, bake_with(world, &p, SourceChoice::Ray, false)?.0)?)
        } else {
            None
        };
        Some(WalkRenderer::new(world, Renderer::new(GpuContext::new()?, world)?, pvs))
    } else {
        None
    };
    let mut results = Vec::new();
    for case in &spec.cases {
        let view = scene.views.get(&case.view).ok_or_else(|| {
            Error::scene(&scene.name, format!("snapshot case '{}': no view '{}'", case.name(), case.view))
        })?;
        let camera = view.camera(case.size[0], case.size[1], scene.near);
        let frame: Frame = match case.mode {
            SnapshotMode::Trace => trace_frame(world, &camera, case.depth).0,
            mode => {
                let m = match mode {
                    SnapshotMode::Brute => FrameMode::Brute,
                    SnapshotMode::Frustum => FrameMode::Frustum,
                    _ => FrameMode::Overlay,
                };
                walk.as_mut().expect("a renderer for GPU cases").render(&camera, case.depth, m)?.0
            }
        };
        let name = case.name();
        let reference_dir = o.reference_dir.join(&name);
        let failed_dir = o.failure_dir.join(&name);
        let result = match read_frame(&reference_dir) {
            Err(_) if o.update => {
                write_frame(&reference_dir, &frame)?;
                SnapshotResult { case: name, passed: true, outcome: "written (update)".into(), comparison: None }
            }
            Err(e) => {
                write_frame(&failed_dir, &frame)?;
                SnapshotResult {
                    case: name,
                    passed: false,
                    outcome: format!(
                        "no reference ({e}); set {UPDATE_ENV}=1 to write it; the actual frame is in {}",
                        failed_dir.display()
                    ),
                    comparison: None,
                }
            }
            Ok(reference) => {
                let c = compare_and_classify(world, &camera, case.depth, &reference, &frame, None, &spec.classify)?;
                let worst = c.max_unexplained_rate();
                let real = c.max_real_rate().unwrap_or(0.0);
                let passed = worst <= case.max_unexplained_id_mismatch
                    && real <= case.max_real_rate
                    && c.flip_mean <= case.max_flip_mean
                    && c.layers.len() == reference.ids.len();
                if passed {
                    SnapshotResult { case: name, passed, outcome: "compared".into(), comparison: Some(c) }
                } else if o.update {
                    write_frame(&reference_dir, &frame)?;
                    SnapshotResult {
                        case: name,
                        passed: true,
                        outcome: "rewritten (update)".into(),
                        comparison: Some(c),
                    }
                } else {
                    write_frame(&failed_dir, &frame)?;
                    write_difference_images(&reference, &frame, c.classes.as_ref(), &failed_dir)?;
                    let outcome = format!("real mismatch {real:.2e} (max {:.2e}), unexplained ID mismatch {worst:.2e} (max {:.2e}), FLIP {:.4} (max {:.4}); actual and difference images in {}", case.max_real_rate, case.max_unexplained_id_mismatch, c.flip_mean, case.max_flip_mean, failed_dir.display());
                    SnapshotResult { case: name, passed, outcome, comparison: Some(c) }
                }
            }
        };
        results.push(result);
    }
    Ok(SnapshotReport { scene: scene.name.clone(), results })
}
