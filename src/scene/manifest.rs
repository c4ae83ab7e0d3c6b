//! The scene manifest `scenes/<name>/scene.toml`: its schema and its validation.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub name: String,
    pub geometry: GeometrySpec,
    #[serde(default)]
    pub mirrors: Vec<MirrorSpec>,
    #[serde(default)]
    pub lights: Vec<LightSpec>,
    #[serde(default)]
    pub shading: ShadingSpec,
    pub view_region: Option<RegionSpec>,
    #[serde(default)]
    pub bake: BakeSpec,
    #[serde(default)]
    pub views: BTreeMap<String, ViewSpecToml>,
    #[serde(default)]
    pub paths: BTreeMap<String, PathSpec>,
    /// Albedo overrides by material name (e.g. for MTL materials whose Kd is 0).
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Camera near plane; default 1e-4 × the scene's bounding diagonal.
    pub near: Option<f32>,
    /// A mirror's vertices may leave its fitted plane by this share of the scene diagonal.
    #[serde(default = "default_planarity")]
    pub planarity_tolerance: f32,
}

fn default_planarity() -> f32 {
    1e-4
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    /// OBJ file, relative to the manifest.
    pub obj: Option<PathBuf>,
    /// Built-in generator name (`paper-hall`, `two-mirrors`, `box-door`, `mirror-45`).
    pub generator: Option<String>,
    #[serde(default)]
    pub params: toml::Table,
    /// Uniform scale then translation applied to the loaded geometry (stress tests use it).
    pub scale: Option<f32>,
    pub translate: Option<[f32; 3]>,
    /// Polygons kept for their ids but neither drawn nor traced (e.g. a duplicated face).
    #[serde(default)]
    pub hide_polygons: Vec<u32>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorSpec {
    pub name: String,
    pub reflectance: f32,
    /// Select polygons by OBJ object/group name ...
    pub object: Option<String>,
    /// ... or by material name ...
    pub material: Option<String>,
    /// ... or by explicit polygon ids ...
    pub polygons: Option<Vec<u32>>,
    /// ... or add a new quad (four corners, counter-clockwise seen from the reflective side).
    pub quad: Option<[[f32; 3]; 4]>,
    /// Albedo of an added quad's diffuse part.
    pub albedo: Option<[f32; 3]>,
    /// Each selected polygon becomes its own mirror (`<name>-<k>`).
    #[serde(default)]
    pub each_polygon: bool,
    /// Flip the fitted normal so that it points along this direction.
    pub normal_hint: Option<[f32; 3]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub albedo: [f32; 3],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    pub position: [f32; 3],
    pub intensity: [f32; 3],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadingSpec {
    #[serde(default = "default_ambient")]
    pub ambient: [f32; 3],
    #[serde(default)]
    pub background: [f32; 3],
    /// Longest edge of the diffuse-shading mesh; default 1/50 of the scene diagonal.
    pub subdivision: Option<f32>,
    #[serde(default)]
    pub two_sided: bool,
}

fn default_ambient() -> [f32; 3] {
    [0.05, 0.05, 0.05]
}

impl Default for ShadingSpec {
    fn default() -> Self {
        ShadingSpec { ambient: default_ambient(), background: [0.0; 3], subdivision: None, two_sided: false }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BakeSpec {
    pub cells: Option<[u32; 3]>,
    /// Boxes where the eye never goes (inside furniture, behind locked doors): the view
    /// cells whose centre lies in one are not sampled.
    #[serde(default)]
    pub unwalkable: Vec<RegionSpec>,
    pub face_grid: Option<u32>,
    pub mirror_grid: Option<u32>,
    pub patch_grid: Option<u32>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewSpecToml {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    #[serde(default = "default_vfov")]
    pub vfov: f32,
    /// A horizontal fov (as in the external scenes' camera.txt), converted for a 4:3 image
    /// unless `hfov_aspect` says otherwise.
    pub hfov: Option<f32>,
    pub hfov_aspect: Option<f32>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_vfov() -> f32 {
    60.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    pub frames: u32,
    pub keyframes: Vec<ViewSpecToml>,
}

impl Manifest {
    pub fn from_str(text: &str, path: &Path) -> Result<Manifest> {
        toml::from_str(text)
            .map_err(|e| Error::Manifest { path: path.to_path_buf(), message: e.to_string().trim_end().to_string() })
    }

    pub fn read(path: &Path) -> Result<Manifest> {
        let text = crate::util::read_input_text(path)?;
        Manifest::from_str(&text, path)
    }
}
