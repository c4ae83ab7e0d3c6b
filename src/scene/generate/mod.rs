//! Built-in scene generators, selected by `geometry.generator` in a manifest.

pub mod analytic;
pub mod paper_hall;

use crate::scene::builder::PolygonSoup;

fn param_f32(params: &toml::Table, key: &str, default: f32) -> Result<f32, String> {
    match params.get(key) {
        None => Ok(default),
        Some(toml::Value::Float(f)) => Ok(*f as f32),
        Some(toml::Value::Integer(i)) => Ok(*i as f32),
        Some(v) => Err(format!("params.{key} must be a number, not {v}")),
    }
}

fn param_u32(params: &toml::Table, key: &str, default: u32) -> Result<u32, String> {
    match params.get(key) {
        None => Ok(default),
        Some(toml::Value::Integer(i)) if *i >= 1 && *i <= u32::MAX as i64 => Ok(*i as u32),
        Some(v) => Err(format!("params.{key} must be a positive integer, not {v}")),
    }
}

/// Runs the named generator.
pub fn generate(name: &str, params: &toml::Table) -> Result<PolygonSoup, String> {
    match name {
        "paper-hall" => {
            let seed = param_u32(params, "seed", 2000)? as u64;
            let quads = param_u32(params, "quads", paper_hall::PAPER_HALL_QUADS as u32)? as usize;
            paper_hall::paper_hall(seed, quads)
        }
        "two-mirrors" => Ok(analytic::two_mirrors(
            param_f32(params, "width", 2.0)?,
            param_f32(params, "height", 2.0)?,
            param_f32(params, "length", 4.0)?,
            param_u32(params, "segments", 8)?,
        )),
        "box-door" => Ok(analytic::box_door()),
        "mirror-45" => Ok(analytic::mirror_45(param_u32(params, "tiles", 8)?)),
        other => Err(format!("unknown generator '{other}' (known: paper-hall, two-mirrors, box-door, mirror-45)")),
    }
}
