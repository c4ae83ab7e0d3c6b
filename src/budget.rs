//! Budgets before allocations: every count, size or depth a user gives is turned into an
//! estimate of the bytes it will allocate and refused, naming the field, the estimate and the
//! limit, before any work starts. Without this a typo (`--depth 4294967295`) aborts in the
//! allocator or gets the process OOM-killed with nothing printed.
//!
//! The limit is half of what the machine can give this process: the smaller of
//! `/proc/meminfo`'s MemAvailable and the address-space rlimit (`ulimit -v`), read once.
//! Half, because the estimates count the largest structures only, not every temporary.

use std::sync::OnceLock;

use crate::error::{Error, Result};

/// Where /proc is absent (not Linux), a conservative 8 GiB machine.
const FALLBACK_BYTES: u64 = 8 << 30;

/// The most bytes one command may plan to allocate.
pub fn limit_bytes() -> u64 {
    static LIMIT: OnceLock<u64> = OnceLock::new();
    *LIMIT.get_or_init(|| {
        let available = mem_available().unwrap_or(FALLBACK_BYTES);
        let rlimit = address_space_limit().unwrap_or(u64::MAX);
        available.min(rlimit) / 2
    })
}

fn mem_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

fn address_space_limit() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = text.lines().find(|l| l.starts_with("Max address space"))?;
    // "Max address space   <soft>   <hard>   bytes": the soft limit is what malloc meets.
    line.trim_start_matches("Max address space").split_whitespace().next()?.parse().ok()
}

/// `count × each`, saturating (an estimate that overflows u64 is over any limit anyway).
pub fn times(count: u64, each: u64) -> u64 {
    count.saturating_mul(each)
}

/// Refuses `bytes` above the limit as a parameter error of `field`; `what` says what would be
/// allocated ("ID layers of a 16384x16384 frame at depth 32").
pub fn check(field: &'static str, what: impl std::fmt::Display, bytes: u64) -> Result<()> {
    check_against(field, what, bytes, limit_bytes())
}

/// [`check`] against an explicit limit (tests; callers with their own share of the budget).
pub fn check_against(field: &'static str, what: impl std::fmt::Display, bytes: u64, limit: u64) -> Result<()> {
    if bytes <= limit {
        return Ok(());
    }
    Err(Error::Param {
        field,
        message: format!(
            "too large: {what} would need about {}, over the memory limit of {} (half of what this machine has available)",
            human(bytes),
            human(limit)
        ),
    })
}

/// The same check for what reading a file would take: the error names the file.
pub fn check_file(path: &std::path::Path, what: impl std::fmt::Display, bytes: u64) -> Result<()> {
    check_against("file", what, bytes, limit_bytes()).map_err(|e| match e {
        Error::Param { message, .. } => Error::io(path, std::io::Error::other(message)),
        other => other,
    })
}

/// The same check for a manifest field: the error names the manifest file and the field.
pub fn check_manifest(path: &std::path::Path, field: &str, what: impl std::fmt::Display, bytes: u64) -> Result<()> {
    check_against("manifest", what, bytes, limit_bytes()).map_err(|e| match e {
        Error::Param { message, .. } => {
            Error::Manifest { path: path.to_path_buf(), message: format!("{field}: {message}") }
        }
        other => other,
    })
}

/// A frame of `layers` ID layers at `width × height`: linear colour (12 bytes a pixel) and
/// 4 bytes a pixel per layer, twice (the frame and its encoded files), refused as `field`.
pub fn check_frame(field: &'static str, width: u32, height: u32, layers: u32) -> Result<()> {
    let pixels = width as u64 * height as u64;
    let bytes = times(times(pixels, 12 + 4 * layers as u64), 2);
    check(field, format!("a {width}x{height} frame with {layers} ID layers"), bytes)
}

/// Bytes in binary units, for messages.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_above_the_limit_naming_field_estimate_and_limit() {
        assert!(check_against("depth", "x", 10, 10).is_ok());
        let e = check_against("depth", "ID layers", times(u64::MAX, 2), 1 << 30).unwrap_err().to_string();
        assert!(e.starts_with("depth: too large: ID layers") && e.contains("PiB") && e.contains("1.0 GiB"), "{e}");
        assert!(limit_bytes() > 0);
    }
}
