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
use crate::output::{read_frame, replace_frame};
use crate::pvs::{BakeParams, Preset};
use crate::tracer::{trace_frame, Frame};
use crate::walk::{FrameMode, PvsRuntime, WalkRenderer};
use crate::world::World;

/// A reference folder's files (each case's folder is replaced as a unit).
const REFERENCE_FILES: &[&str] = &["color.exr", "color.png", "ids.exr"];
/// A failed case's folder: the actual frame and its difference images.
const FAILURE_FILES: &[&str] = &["color.exr", "color.png", "ids.exr", "difference.png", "ids-difference-layer*"];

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

/// The most cases one spec may hold (each renders a frame).
pub const MAX_CASES: usize = 10_000;

impl SnapshotSpec {
    pub fn read(path: &Path) -> Result<SnapshotSpec> {
        SnapshotSpec::parse(&crate::util::read_input_text(path)?, path)
    }

    /// [`SnapshotSpec::read`] on text already read (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<SnapshotSpec> {
        let s: SnapshotSpec =
            toml::from_str(text).map_err(|e| Error::Manifest { path: path.to_path_buf(), message: e.to_string() })?;
        s.validate(path)?;
        Ok(s)
    }

    /// Every value of the spec checked before anything is rendered, each error naming the file
    /// and the field: the classifier's tolerances, every case's size and depth (within the
    /// frame budget and the renderer's bounce limit), its bounds (finite shares), and its view,
    /// whose name becomes the reference's folder name (a plain name, never a path).
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |message: String| Error::Manifest { path: path.to_path_buf(), message };
        if self.cases.is_empty() {
            return Err(bad("cases: the snapshot list is empty".into()));
        }
        if self.cases.len() > MAX_CASES {
            return Err(bad(format!("cases: {} cases, at most {MAX_CASES}", self.cases.len())));
        }
        self.classify.validate(path, "classify")?;
        let mut names = std::collections::HashSet::new();
        for (k, c) in self.cases.iter().enumerate() {
            let f = |name: &str| format!("cases[{k}].{name}");
            crate::util::plain_name(&c.view).map_err(|e| bad(format!("{}: {e}", f("view"))))?;
            // The folder is named by view, mode, size and depth: a view within the limit can
            // still make a name past it.
            crate::util::plain_name(&c.name())
                .map_err(|e| bad(format!("{}: the case's folder name {e}", f("view"))))?;
            let [w, h] = c.size;
            if w == 0 || h == 0 || w > 16384 || h > 16384 {
                return Err(bad(format!("{}: {w}x{h}: each side must be in 1..=16384", f("size"))));
            }
            let max_depth = match c.mode {
                SnapshotMode::Trace => crate::tracer::frame::MAX_TRACE_DEPTH,
                _ => crate::gpu::frame::MAX_LAYERS as u32 - 1,
            };
            if c.depth > max_depth {
                return Err(bad(format!(
                    "{}: {}: at most {max_depth} bounces in {:?} mode",
                    f("depth"),
                    c.depth,
                    c.mode
                )));
            }
            crate::budget::check_manifest(
                path,
                &f("size"),
                format!("a {w}x{h} frame with {} ID layers", c.depth + 1),
                crate::budget::times(crate::budget::times(w as u64 * h as u64, 12 + 4 * (c.depth as u64 + 1)), 4),
            )?;
            for (name, v) in [
                ("max_unexplained_id_mismatch", c.max_unexplained_id_mismatch),
                ("max_real_rate", c.max_real_rate),
                ("max_flip_mean", c.max_flip_mean),
            ] {
                crate::util::check_value(path, &f(name), v, 0.0, 1.0)?;
            }
            if !names.insert(c.name()) {
                return Err(bad(format!(
                    "cases[{k}]: a second case named '{}' (view, mode, size and depth)",
                    c.name()
                )));
            }
        }
        Ok(())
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
                replace_frame("update", &reference_dir, REFERENCE_FILES, &frame, |_| Ok(()))?;
                SnapshotResult { case: name, passed: true, outcome: "written (update)".into(), comparison: None }
            }
            Err(e) => {
                replace_frame("failures", &failed_dir, FAILURE_FILES, &frame, |_| Ok(()))?;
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
                    replace_frame("update", &reference_dir, REFERENCE_FILES, &frame, |_| Ok(()))?;
                    SnapshotResult {
                        case: name,
                        passed: true,
                        outcome: "rewritten (update)".into(),
                        comparison: Some(c),
                    }
                } else {
                    replace_frame("failures", &failed_dir, FAILURE_FILES, &frame, |d| {
                        write_difference_images(&reference, &frame, c.classes.as_ref(), d)
                    })?;
                    let outcome = format!("real mismatch {real:.2e} (max {:.2e}), unexplained ID mismatch {worst:.2e} (max {:.2e}), FLIP {:.4} (max {:.4}); actual and difference images in {}", case.max_real_rate, case.max_unexplained_id_mismatch, c.flip_mean, case.max_flip_mean, failed_dir.display());
                    SnapshotResult { case: name, passed, outcome, comparison: Some(c) }
                }
            }
        };
        results.push(result);
    }
    Ok(SnapshotReport { scene: scene.name.clone(), results })
}
