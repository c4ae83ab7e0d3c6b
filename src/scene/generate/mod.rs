//! Built-in scene generators, selected by `geometry.generator` in a manifest.

pub mod analytic;
pub mod paper_hall;

use crate::scene::builder::PolygonSoup;

/// Generated dimensions: finite, positive and at most this (scene units), so that areas and
/// the scene diagonal stay far from f32 overflow.
const MAX_DIMENSION: f32 = 1e6;

/// What one generated polygon costs at least once loaded: the soup, the scene's copy, its BVH
/// triangles and the shading mesh's smallest subdivision.
const BYTES_PER_POLYGON: u64 = 512;

fn param_f32(params: &toml::Table, key: &str, default: f32) -> Result<f32, String> {
    let v = match params.get(key) {
        None => return Ok(default),
        Some(toml::Value::Float(f)) => *f,
        Some(toml::Value::Integer(i)) => *i as f64,
        Some(v) => return Err(format!("params.{key} must be a number, not {v}")),
    };
    if !(v.is_finite() && v > 0.0 && v <= MAX_DIMENSION as f64) {
        return Err(format!("params.{key} = {v}: must be a finite positive length of at most {MAX_DIMENSION:e}"));
    }
    Ok(v as f32)
}

fn param_u32(params: &toml::Table, key: &str, default: u32) -> Result<u32, String> {
    match params.get(key) {
        None => Ok(default),
        Some(toml::Value::Integer(i)) if *i >= 1 && *i <= u32::MAX as i64 => Ok(*i as u32),
        Some(v) => Err(format!("params.{key} must be a positive integer, not {v}")),
    }
}

/// Unknown parameters are refused: a misspelt one would silently fall back to its default.
fn known_params(name: &str, params: &toml::Table, known: &[&str]) -> Result<(), String> {
    match params.keys().find(|k| !known.contains(&k.as_str())) {
        Some(k) => Err(format!(
            "params.{k}: generator '{name}' has no such parameter (it takes: {})",
            if known.is_empty() { "none".to_string() } else { known.join(", ") }
        )),
        None => Ok(()),
    }
}

/// Refuses a generator parameter whose polygon count would not fit in memory.
fn polygon_budget(key: &str, value: u64, polygons: f64) -> Result<(), String> {
    let bytes = (polygons * BYTES_PER_POLYGON as f64).min(u64::MAX as f64) as u64;
    crate::budget::check("params", format!("{polygons:.3e} polygons"), bytes).map_err(|e| match e {
        crate::Error::Param { message, .. } => format!("params.{key} = {value}: {message}"),
        other => other.to_string(),
    })
}

/// Runs the named generator.
pub fn generate(name: &str, params: &toml::Table) -> Result<PolygonSoup, String> {
    match name {
        "paper-hall" => {
            known_params(name, params, &["seed", "quads"])?;
            let seed = param_u32(params, "seed", 2000)? as u64;
            let quads = param_u32(params, "quads", paper_hall::PAPER_HALL_QUADS as u32)?;
            polygon_budget("quads", quads as u64, quads as f64)?;
            paper_hall::paper_hall(seed, quads as usize).map_err(|e| format!("params.quads = {quads}: {e}"))
        }
        "two-mirrors" => {
            known_params(name, params, &["width", "height", "length", "segments"])?;
            let segments = param_u32(params, "segments", 8)?;
            polygon_budget("segments", segments as u64, 2.0 * segments as f64 + 4.0)?;
            Ok(analytic::two_mirrors(
                param_f32(params, "width", 2.0)?,
                param_f32(params, "height", 2.0)?,
                param_f32(params, "length", 4.0)?,
                segments,
            ))
        }
        "box-door" => {
            known_params(name, params, &[])?;
            Ok(analytic::box_door())
        }
        "mirror-45" => {
            known_params(name, params, &["tiles"])?;
            let tiles = param_u32(params, "tiles", 8)?;
            polygon_budget("tiles", tiles as u64, (tiles as f64).powi(2) + 1.0)?;
            Ok(analytic::mirror_45(tiles))
        }
        "dense-sphere" => {
            known_params(name, params, &["rings", "segments"])?;
            let (rings, segments) = (param_u32(params, "rings", 96)?, param_u32(params, "segments", 192)?);
            if rings < 2 || segments < 3 {
                return Err(format!("params.rings {rings}, params.segments {segments}: need rings ≥ 2, segments ≥ 3"));
            }
            polygon_budget("rings", rings as u64, rings as f64 * segments as f64 + 12.0)?;
            Ok(analytic::dense_sphere(rings, segments))
        }
        other => Err(format!(
            "unknown generator '{other}' (known: paper-hall, two-mirrors, box-door, mirror-45, dense-sphere)"
        )),
    }
}
