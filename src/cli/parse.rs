//! Parsing of the values flags take (sizes, vectors); messages name the flag.

use crate::error::{Error, Result};
use crate::util::Named;

/// The value parser of a flag taking one of `T`'s names (clap lists them in `--help`).
pub fn named<T: Named>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(T::ALL.iter().map(|v| v.name())).try_map(|s| s.parse::<T>())
}

/// Parses "WxH" given to `--size`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    parse_size_flag("--size", s)
}

/// Parses "WxH" given to `flag` (the message names it).
pub fn parse_size_flag(flag: &str, s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| Error::Usage(format!("{flag} '{s}': expected WIDTHxHEIGHT, e.g. 640x480")))?;
    let w: u32 = w.trim().parse().map_err(|_| Error::Usage(format!("{flag} '{s}': bad width")))?;
    let h: u32 = h.trim().parse().map_err(|_| Error::Usage(format!("{flag} '{s}': bad height")))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::Usage(format!("{flag} '{s}': each side must be in 1..=16384")));
    }
    Ok((w, h))
}

/// Refuses a count flag outside `1..=max` (zero samples would report a miss rate of 0).
pub fn check_count(flag: &str, v: u32, max: u32) -> Result<()> {
    if v == 0 || v > max {
        return Err(Error::Usage(format!("{flag} {v}: must be in 1..={max}")));
    }
    Ok(())
}

/// Refuses a non-finite threshold: a NaN comparison never fails, so the check would be void.
pub fn check_threshold(flag: &str, v: Option<f64>) -> Result<()> {
    match v {
        Some(x) if !x.is_finite() => Err(Error::Usage(format!("{flag} {x}: a threshold must be a finite number"))),
        _ => Ok(()),
    }
}

/// Parses "x,y,z" into a finite vector.
pub fn parse_vec3(flag: &str, s: &str) -> Result<glam::Vec3> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || Error::Usage(format!("{flag} '{s}': expected three finite numbers x,y,z"));
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut v = [0.0f32; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p.trim().parse().map_err(|_| bad())?;
        if !v[i].is_finite() {
            return Err(bad());
        }
    }
    Ok(glam::Vec3::from_array(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_size_rejects_garbage() {
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        assert!(parse_size("640").is_err());
        assert!(parse_size("0x10").is_err());
        assert!(parse_vec3("--eye", "1,nan,2").is_err());
        assert!(parse_vec3("--eye", "1,2").is_err());
    }
}
