//! Tolerances declared as data beside a scene (`scenes/<name>/tolerances.toml`): the tests read
//! their thresholds from here, not from code. A missing file or an empty list is an error.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// GPU brute-force frames against the ray tracer.
    #[serde(default)]
    pub raster_vs_tracer: Vec<RasterVsTracer>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RasterVsTracer {
    /// View names, or `["*"]` for every named view.
    pub views: Vec<String>,
    pub size: [u32; 2],
    pub depth: u32,
    /// Per ID layer.
    pub max_unexplained_id_mismatch: f64,
    pub max_flip_mean: f64,
    /// Largest colour difference (any channel) at pixels that see a reflection and whose ID
    /// layers all agree with the tracer's, at depths 1 and 3: the blend's arithmetic.
    pub max_reflected_colour_difference: f64,
    /// Why a looser value than the defaults (1e-4, 0.02), if it is.
    pub reason: Option<String>,
}

impl RasterVsTracer {
    pub fn applies_to(&self, view: &str) -> bool {
        self.views.iter().any(|v| v == "*" || v == view)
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
}
