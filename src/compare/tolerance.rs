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
    /// `edge`: the tested polygon is seen by the tracer within this many pixels of the centre,
    /// or would be with every outline this near moved across it (docs/CONVENTIONS.md).
    pub edge_delta_px: f64,
}

/// δ = one 8-bit sub-pixel step, 1/256 px: lavapipe and llvmpipe snap vertices to that grid
/// (each moves by up to 2.8e-3 px), as Direct3D requires of GPUs. 1e-3 left neighbouring
/// triangles 1.5e-3 px across a shared edge `real` in scenes that were not tuned for (the
/// Stanford bunny). A rasteriser with fewer sub-pixel bits (Vulkan allows 4) needs a larger δ,
/// set beside the scene.
impl ClassifyTolerance {
    /// The largest δ accepted: a few pixels already call most mismatches edges.
    pub const MAX_EDGE_DELTA_PX: f64 = 4.0;
    /// The largest relative ε accepted for a tie.
    pub const MAX_TIE_EPSILON: f64 = 1e-2;

    /// Refuses a tolerance that would turn every mismatch into a tie or an edge (NaN, ∞,
    /// negative, or beyond the maxima), naming the file and `section.field`.
    pub fn validate(&self, path: &Path, section: &str) -> Result<()> {
        crate::util::check_value(
            path,
            &format!("{section}.tie_epsilon"),
            self.tie_epsilon,
            0.0,
            Self::MAX_TIE_EPSILON,
        )?;
        crate::util::check_value(
            path,
            &format!("{section}.edge_delta_px"),
            self.edge_delta_px,
            0.0,
            Self::MAX_EDGE_DELTA_PX,
        )
    }
}

impl Default for ClassifyTolerance {
    fn default() -> Self {
        ClassifyTolerance { tie_epsilon: 1e-6, edge_delta_px: 1.0 / 256.0 }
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
        Tolerances::parse(&crate::util::read_input_text(path)?, path)
    }

    /// [`Tolerances::read`] on text already read (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Tolerances> {
        let t: Tolerances =
            toml::from_str(text).map_err(|e| Error::Manifest { path: path.to_path_buf(), message: e.to_string() })?;
        if t.raster_vs_tracer.is_empty() {
            return Err(Error::Manifest {
                path: path.to_path_buf(),
                message: "raster_vs_tracer: the tolerance list is empty".into(),
            });
        }
        t.classify.validate(path, "classify")?;
        for (k, r) in t.raster_vs_tracer.iter().enumerate() {
            let f = |name: &str| format!("raster_vs_tracer[{k}].{name}");
            let rates = [
                ("max_tie_rate", r.max_tie_rate),
                ("max_edge_rate", r.max_edge_rate),
                ("max_flip_mean", r.max_flip_mean),
                ("max_reflected_colour_difference", r.max_reflected_colour_difference),
                ("measured.tie_rate", r.measured.tie_rate),
                ("measured.edge_rate", r.measured.edge_rate),
                ("measured.flip_mean", r.measured.flip_mean),
                ("measured.reflected_colour_difference", r.measured.reflected_colour_difference),
            ];
            for (name, v) in rates {
                crate::util::check_value(path, &f(name), v, 0.0, 1.0)?;
            }
            if r.size.iter().any(|&s| s == 0 || s > 16384) {
                return Err(Error::Manifest {
                    path: path.to_path_buf(),
                    message: format!("{}: {:?}: each side must be in 1..=16384", f("size"), r.size),
                });
            }
            if r.depths.is_empty() || r.depths.iter().any(|&d| d > 4) {
                return Err(Error::Manifest {
                    path: path.to_path_buf(),
                    message: format!("{}: {:?}: one or more depths, each in 0..=4", f("depths"), r.depths),
                });
            }
            if r.views.is_empty() {
                return Err(Error::Manifest { path: path.to_path_buf(), message: format!("{}: no views", f("views")) });
            }
        }
        Ok(t)
    }

    /// The classifier's tolerances beside a scene's manifest, or the defaults where the scene
    /// has no `tolerances.toml` (a user's scene).
    pub fn classify_beside(manifest: &Path) -> Result<ClassifyTolerance> {
        let p = Self::beside(manifest);
        // Anything there (a FIFO, a folder) is read and refused by the checked reader, not
        // taken for an absent file.
        if std::fs::symlink_metadata(&p).is_err() {
            return Ok(ClassifyTolerance::default());
        }
        Ok(Tolerances::read(&p)?.classify)
    }

    /// Where a scene's tolerances live: `tolerances.toml` beside its manifest.
    pub fn beside(manifest: &Path) -> std::path::PathBuf {
        manifest.with_file_name("tolerances.toml")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(measured: Measured) -> RasterVsTracer {
        RasterVsTracer {
            views: vec!["hall".into(), "stairs".into()],
            size: [100, 100],
            depths: vec![1],
            max_real: 0,
            max_tie_rate: 3e-4,
            max_edge_rate: 3e-4,
            max_flip_mean: 3e-3,
            max_reflected_colour_difference: 3e-4,
            measured,
            reason: None,
        }
    }

    #[test]
    fn bounds_up_to_three_times_the_measured_value_or_floor_are_tight() {
        // Rates' floor is one pixel of 100 × 100 = 1e-4: bounds of 3e-4 are tight at measured 0.
        let zero = Measured { tie_rate: 0.0, edge_rate: 0.0, flip_mean: 0.0, reflected_colour_difference: 0.0 };
        assert!(entry(zero).loose_bounds().is_empty());
        // Measured above the floor: the bound may be three times that, not more.
        let m = Measured { tie_rate: 2e-4, edge_rate: 1e-4, flip_mean: 1e-3, reflected_colour_difference: 5e-5 };
        let mut t = entry(m);
        t.max_tie_rate = 6e-4;
        assert!(t.loose_bounds().is_empty());
        t.max_tie_rate = 6.1e-4;
        t.max_edge_rate = 3.1e-4;
        t.max_flip_mean = 3.1e-3;
        t.max_reflected_colour_difference = 3.1e-4;
        assert_eq!(
            t.loose_bounds(),
            vec![
                ("max_tie_rate", 6.1e-4, 2e-4),
                ("max_edge_rate", 3.1e-4, 1e-4),
                ("max_flip_mean", 3.1e-3, 1e-3),
                ("max_reflected_colour_difference", 3.1e-4, 5e-5),
            ]
        );
        // A frame twice as large halves the rate floor: 3e-4 is then loose at measured 0.
        let mut t = entry(zero);
        t.size = [200, 100];
        assert_eq!(t.loose_bounds().iter().map(|l| l.0).collect::<Vec<_>>(), ["max_tie_rate", "max_edge_rate"]);
    }

    #[test]
    fn views_apply_by_name_or_wildcard() {
        let zero = Measured { tie_rate: 0.0, edge_rate: 0.0, flip_mean: 0.0, reflected_colour_difference: 0.0 };
        let mut t = entry(zero);
        assert!(t.applies_to("stairs") && t.applies_to("hall") && !t.applies_to("roof"));
        t.views = vec!["*".into()];
        assert!(t.applies_to("roof"));
    }

    #[test]
    fn classify_tolerances_beside_a_manifest_or_the_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let manifest = dir.path().join("scene.toml");
        assert_eq!(Tolerances::classify_beside(&manifest).unwrap(), ClassifyTolerance::default());
        std::fs::write(
            dir.path().join("tolerances.toml"),
            "[classify]\ntie_epsilon = 1e-5\nedge_delta_px = 0.01\n[[raster_vs_tracer]]\nviews = [\"*\"]\nsize = [8, 8]\ndepths = [1]\nmax_real = 0\nmax_tie_rate = 0.0\nmax_edge_rate = 0.0\nmax_flip_mean = 0.0\nmax_reflected_colour_difference = 0.0\nmeasured = { tie_rate = 0.0, edge_rate = 0.0, flip_mean = 0.0, reflected_colour_difference = 0.0 }\n",
        )
        .unwrap();
        let t = Tolerances::classify_beside(&manifest).unwrap();
        assert_eq!(t, ClassifyTolerance { tie_epsilon: 1e-5, edge_delta_px: 0.01 });
    }
}
