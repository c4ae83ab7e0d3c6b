//! Tolerances declared as data beside a scene (`scenes/<name>/tolerances.toml`): the tests read
//! their thresholds from here, not from code, each bound beside the value it was set from. A
//! missing file or an empty list is an error.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// How mismatches are classified (defaults where absent).
    #[serde(default)]
    pub classify: ClassifyTolerance,
    /// GPU brute-force frames against the ray tracer.
    #[serde(default)]
    pub raster_vs_tracer: Vec<RasterVsTracer>,
}

/// The classifier's two numbers ([`super::classify`]).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifyTolerance {
    /// `tie`: |t_a − t_b| ≤ ε·max(t_a, t_b) along the same f64 ray. 1e-6: coplanar duplicates
    /// meet at ~1e-15; a surface 1 mm above another 10 m away is 1e-4 apart and is not a tie.
    pub tie_epsilon: f64,
    /// `edge`: the other polygon is seen by the tracer within this many pixels of the centre.
    pub edge_delta_px: f64,
}

impl Default for ClassifyTolerance {
    fn default() -> Self {
        ClassifyTolerance { tie_epsilon: 1e-6, edge_delta_px: 1e-3 }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RasterVsTracer {
    /// View names, or `["*"]` for every named view.
    pub views: Vec<String>,
    pub size: [u32; 2],
    /// Bounce depths compared (the figures are at 1 and 3).
    pub depths: Vec<u32>,
    /// `real` pixels allowed per ID layer (a count: 0 means none).
    pub max_real: usize,
    /// Per layer, share of the frame classified `tie` / `edge`: a bug that moves edges by a
    /// fraction of δ would show here first.
    pub max_tie_rate: f64,
    pub max_edge_rate: f64,
    pub max_flip_mean: f64,
    /// Largest colour difference (any channel) at pixels that see a reflection and whose ID
    /// layers all agree with the tracer's, at depths 1 and 3: the blend's arithmetic.
    pub max_reflected_colour_difference: f64,
    /// What the bounds were set from (worst over views, depths and the adapters present).
    pub measured: Measured,
    /// Why a bound is more than [`BOUND_FACTOR`] × its measured value (or floor), if one is.
    pub reason: Option<String>,
}

/// The measured values beside the bounds (same names without `max_`).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    pub tie_rate: f64,
    pub edge_rate: f64,
    pub flip_mean: f64,
    pub reflected_colour_difference: f64,
}

/// A bound may be this multiple of its measured value (or of the floor below) without a reason.
pub const BOUND_FACTOR: f64 = 3.0;

impl RasterVsTracer {
    pub fn applies_to(&self, view: &str) -> bool {
        self.views.iter().any(|v| v == "*" || v == view)
    }

    /// The bounds that exceed [`BOUND_FACTOR`] × max(measured, floor): (name, bound, measured).
    /// Floors: one pixel of the frame for rates, 1e-3 for FLIP (two renderers of one image
    /// differ in the last bit of sRGB rounding), 1e-4 for a colour difference.
    pub fn loose_bounds(&self) -> Vec<(&'static str, f64, f64)> {
        let px = 1.0 / (self.size[0] as f64 * self.size[1] as f64);
        let m = &self.measured;
        [
            ("max_tie_rate", self.max_tie_rate, m.tie_rate, px),
            ("max_edge_rate", self.max_edge_rate, m.edge_rate, px),
            ("max_flip_mean", self.max_flip_mean, m.flip_mean, 1e-3),
            (
                "max_reflected_colour_difference",
                self.max_reflected_colour_difference,
                m.reflected_colour_difference,
                1e-4,
            ),
        ]
        .into_iter()
        .filter(|&(_, bound, measured, floor)| bound > BOUND_FACTOR * measured.max(floor) * (1.0 + 1e-9))
        .map(|(name, bound, measured, _)| (name, bound, measured))
        .collect()
    }
}

impl Tolerances {
    pub fn read(path: &Path) -> Result<Tolerances> {
        let t: Tolerances = crate::util::read_toml(path)?;
        if t.raster_vs_tracer.is_empty() {
            return Err(Error::Manifest {
                path: path.to_path_buf(),
                message: "raster_vs_tracer: the tolerance list is empty".into(),
            });
        }
        Ok(t)
    }

    /// The classifier's tolerances beside a scene's manifest, or the defaults where the scene
    /// has no `tolerances.toml` (a user's scene).
    pub fn classify_beside(manifest: &Path) -> Result<ClassifyTolerance> {
        let p = manifest.with_file_name("tolerances.toml");
        if !p.is_file() {
            return Ok(ClassifyTolerance::default());
        }
        Ok(Tolerances::read(&p)?.classify)
    }
}
